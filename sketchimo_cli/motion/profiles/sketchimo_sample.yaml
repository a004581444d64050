# Built-in SketchiMo skeleton profile: the project's sample humanoid (sample_motions/*.bvh: 22 joints, T-pose, Y up, facing +Z).
# Derived from walk.bvh (300 frames) + wave.bvh (240 frames) + jump.bvh (210 frames) with the local rotations of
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
# Same joint names as a Mixamo rig without fingers and *_End joints (detect.none_of tells
# them apart); the clips are synthetic, so the knees and elbows are exact hinges.
profile: 1
name: sketchimo_sample
description: "the project's sample humanoid (sample_motions/*.bvh: 22 joints, T-pose, Y up, facing +Z)"
detect:
  all_of: [Hips, Spine, Spine1, Spine2, Neck, Head, LeftShoulder, LeftArm, LeftForeArm, LeftHand, RightShoulder, RightArm, RightForeArm, RightHand, LeftUpLeg, LeftLeg, LeftFoot, LeftToeBase, RightUpLeg, RightLeg, RightFoot, RightToeBase]
  none_of: [HeadTop_End, LeftToe_End, RightToe_End, LeftHandIndex1, RightHandIndex1, LeftHandThumb1, RightHandThumb1]
joints:
  # LeftLeg: swing share 1.0000, total share 1.0000; flexion observed 0.0..96.5 deg; x component observed 0.0..96.5
  - name: LeftLeg
    dof: hinge
    axis: [1, 0, 0]
    limits: {x: [-15, 150]}
    rigidity: 1.0
  # RightLeg: swing share 1.0000, total share 1.0000; flexion observed 0.0..96.5 deg; x component observed 0.0..96.5
  - name: RightLeg
    dof: hinge
    axis: [1, 0, 0]
    limits: {x: [-15, 150]}
    rigidity: 1.0
  # LeftForeArm: swing share 1.0000, total share 1.0000; flexion observed 12.0..38.0 deg; y component observed -38.0..-12.0
  - name: LeftForeArm
    dof: hinge
    axis: [0, -1, 0]
    limits: {y: [-150, 10]}
    rigidity: 1.0
  # RightForeArm: swing share 1.0000, total share 1.0000; flexion observed 12.0..119.0 deg; y component observed 12.0..119.0
  - name: RightForeArm
    dof: hinge
    axis: [0, 1, 0]
    limits: {y: [-11, 151]}
    rigidity: 1.0
  # Neck: bone (locked twist axis) [0, 1, 0]; swing share of axis 1 0.988; observed twist -2.4..1.7 deg = 27.6% of the rotation (kept, not editable)
  - name: Neck
    dof: two_dof
    axes: [[-1, 0, -0.027], [-0.027, 0, 1]]
    limits: {x: [-45, 46], y: [-45, 45], z: [-45, 45]}
    rigidity: 1.5
  # LeftShoulder: bone (locked twist axis) [1, 0, 0]; swing share of axis 1 1.000; observed twist 0.0..0.0 deg = 0.0% of the rotation (kept, not editable)
  - name: LeftShoulder
    dof: two_dof
    axes: [[0, 0, 1], [0, -1, 0]]
    limits: {x: [-25, 25], y: [-25, 25], z: [-28, 22]}
    rigidity: 3.0
  # RightShoulder: bone (locked twist axis) [-1, 0, 0]; swing share of axis 1 1.000; observed twist 0.0..0.0 deg = 0.0% of the rotation (kept, not editable)
  - name: RightShoulder
    dof: two_dof
    axes: [[0, 0, -1], [0, -1, 0]]
    limits: {x: [-25, 25], y: [-25, 25], z: [-27, 28]}
    rigidity: 3.0
  # Hips: trunk (stiffer)
  - name: Hips
    dof: ball
    rigidity: 2.0
  # Spine: trunk (stiffer)
  - name: Spine
    dof: ball
    rigidity: 2.0
  # Spine1: trunk (stiffer)
  - name: Spine1
    dof: ball
    rigidity: 2.0
  # Spine2: trunk (stiffer)
  - name: Spine2
    dof: ball
    rigidity: 2.0
