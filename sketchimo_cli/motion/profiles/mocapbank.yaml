# Built-in SketchiMo skeleton profile: MocapBank (19 joints: Collar/Shoulder/Elbow/Wrist, Hip/Knee/Ankle).
# Derived from mocapbank_test_mocapbank.bvh (455 frames) with the local rotations of
# sketchimo_cli.motion.kinematics.local_rotations and the helpers in
# sketchimo_cli.motion.profiles (swing_twist, fit_hinge_axis); tests/test_profiles.py
# re-checks the shares and the limits against the clip:
#  * hinge axis: the twist about the bone (child OFFSET direction) is removed (swing-twist
#    split), then the principal axis of the remaining swing rotation vectors (SVD) is taken,
#    signed so flexion is positive. "swing share" = share of the bending (squared angle) the
#    axis explains; "total share" = share of the whole rotation, twist included (the solver
#    keeps the captured twist: it edits by R = R_orig @ exp(v), v along the axis).
#  * hinge limits (on the rotation-vector component of the axis's largest coordinate):
#    the union of an anatomical range for the flexion angle (knee/elbow (-10, 150),
#    finger (-10, 100), thumb (-30, 70) deg, scaled by that coordinate) and the observed
#    range widened by 15 deg.
#  * two_dof (neck, clavicles): the locked twist axis is the bone direction (from the OFFSETs);
#    the allowed axes are the principal swing axis and its cross product with the bone. Limits
#    on all three components: union of observed range +-15 deg and the clip median
#    +-45 (neck) / +-25 (clavicle) deg; omitted when the rotation
#    reaches 150 deg (the rotation vector wraps near 180 deg and a box is meaningless).
#  * ball joints: no limits (one clip per family is too narrow a sample to bound 3-DoF joints).
#  * rigidity: hand-set, not derived: trunk 2, clavicles 3, neck 1.5, others 1.
# Here "LeftShoulder" is the upper arm (ball) and "LeftCollar" the clavicle.
profile: 1
name: mocapbank
description: "MocapBank (19 joints: Collar/Shoulder/Elbow/Wrist, Hip/Knee/Ankle)"
detect:
  all_of: [Hips, Chest, Chest2, Neck, Head, LeftCollar, LeftShoulder, LeftElbow, LeftWrist, RightCollar, RightShoulder, RightElbow, RightWrist, LeftHip, LeftKnee, LeftAnkle, RightHip, RightKnee, RightAnkle]
joints:
  # LeftKnee: swing share 0.9997, total share 0.9992; flexion observed -3.5..107.0 deg; x component observed -3.4..107.0
  - name: LeftKnee
    dof: hinge
    axis: [1, 0.006, -0.01]
    limits: {x: [-19, 150]}
    rigidity: 1.0
  # RightKnee: swing share 0.9999, total share 0.9998; flexion observed 3.6..145.4 deg; x component observed 3.6..145.3
  - name: RightKnee
    dof: hinge
    axis: [1, -0.028, -0.009]
    limits: {x: [-12, 161]}
    rigidity: 1.0
  # LeftElbow: swing share 0.9905, total share 0.9903; flexion observed 13.0..68.6 deg; x component observed -67.6..-10.8
  - name: LeftElbow
    dof: hinge
    axis: [-0.97, -0.091, 0.223]
    limits: {x: [-146, 10]}
    rigidity: 1.0
  # RightElbow: swing share 0.9880, total share 0.9765; flexion observed 16.4..72.9 deg; x component observed -72.0..-12.5
  - name: RightElbow
    dof: hinge
    axis: [-0.964, 0.089, -0.25]
    limits: {x: [-145, 10]}
    rigidity: 1.0
  # Neck: bone (locked twist axis) [0.011, 0.924, 0.382]; swing share of axis 1 0.781; observed twist -9.4..13.2 deg = 21.0% of the rotation (kept, not editable)
  - name: Neck
    dof: two_dof
    axes: [[0.988, 0.05, -0.148], [-0.156, 0.379, -0.912]]
    limits: {x: [-52, 39], y: [-41, 50], z: [-42, 49]}
    rigidity: 1.5
  # LeftCollar: bone (locked twist axis) [0.974, -0.187, 0.125]; swing share of axis 1 1.000; observed twist -0.8..-0.8 deg = 96.1% of the rotation (kept, not editable)
  - name: LeftCollar
    dof: two_dof
    axes: [[-0.225, -0.784, 0.579], [-0.01, -0.592, -0.806]]
    limits: {x: [-26, 25], y: [-25, 26], z: [-26, 25]}
    rigidity: 3.0
  # RightCollar: bone (locked twist axis) [-0.981, -0.146, 0.125]; swing share of axis 1 1.000; observed twist 0.8..0.8 deg = 95.6% of the rotation (kept, not editable)
  - name: RightCollar
    dof: two_dof
    axes: [[0.192, -0.737, 0.648], [-0.003, 0.66, 0.752]]
    limits: {x: [-26, 25], y: [-25, 26], z: [-26, 25]}
    rigidity: 3.0
  # Hips: trunk (stiffer)
  - name: Hips
    dof: ball
    rigidity: 2.0
  # Chest: trunk (stiffer)
  - name: Chest
    dof: ball
    rigidity: 2.0
  # Chest2: trunk (stiffer)
  - name: Chest2
    dof: ball
    rigidity: 2.0
