# Built-in SketchiMo skeleton profile: Ubisoft LaFAN1 (22 joints; bones along local +X, zero pose not upright).
# Derived from lafan1_push1_subject2.bvh (3066 frames) with the local rotations of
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
# The zero-rotation pose has every bone along its parent's +X, so clavicle rotations are near
# 180 deg from the identity and get no limits (see the two_dof rule).
profile: 1
name: lafan1
description: "Ubisoft LaFAN1 (22 joints; bones along local +X, zero pose not upright)"
detect:
  all_of: [Hips, LeftUpLeg, LeftLeg, LeftFoot, LeftToe, RightUpLeg, RightLeg, RightFoot, RightToe, Spine, Spine1, Spine2, Neck, Head, LeftShoulder, LeftArm, LeftForeArm, LeftHand, RightShoulder, RightArm, RightForeArm, RightHand]
  none_of: [LeftToeBase, LHipJoint, HeadTop_End]
joints:
  # LeftLeg: swing share 0.9985, total share 0.9661; flexion observed 13.5..158.0 deg; z component observed -157.4..-13.3
  - name: LeftLeg
    dof: hinge
    axis: [0, 0.058, -0.998]
    limits: {z: [-173, 10]}
    rigidity: 1.0
  # RightLeg: swing share 0.9994, total share 0.9720; flexion observed 11.8..160.9 deg; z component observed -160.6..-11.3
  - name: RightLeg
    dof: hinge
    axis: [0, -0.071, -0.997]
    limits: {z: [-176, 10]}
    rigidity: 1.0
  # LeftForeArm: swing share 0.9753, total share 0.9617; flexion observed 17.7..98.5 deg; z component observed -105.4..-15.9
  - name: LeftForeArm
    dof: hinge
    axis: [0, -0.357, -0.934]
    limits: {z: [-141, 10]}
    rigidity: 1.0
  # RightForeArm: swing share 0.9915, total share 0.9902; flexion observed 20.9..135.3 deg; z component observed -136.8..-20.1
  - name: RightForeArm
    dof: hinge
    axis: [0, 0.175, -0.985]
    limits: {z: [-152, 10]}
    rigidity: 1.0
  # Neck: bone (locked twist axis) [1, 0, 0]; swing share of axis 1 0.768; observed twist -25.6..33.9 deg = 25.8% of the rotation (kept, not editable)
  - name: Neck
    dof: two_dof
    axes: [[0, 0.267, 0.964], [0, -0.964, 0.267]]
    limits: {x: [-48, 49], y: [-40, 51], z: [-42, 54]}
    rigidity: 1.5
  # LeftShoulder: bone (locked twist axis) [1, 0, 0]; swing share of axis 1 0.995; observed twist -180.0..180.0 deg = 98.8% of the rotation (kept, not editable); no limits: rotation reaches 180 deg
  - name: LeftShoulder
    dof: two_dof
    axes: [[0, 0.998, 0.069], [0, -0.069, 0.998]]
    rigidity: 3.0
  # RightShoulder: bone (locked twist axis) [1, 0, 0]; swing share of axis 1 0.990; observed twist -180.0..180.0 deg = 98.4% of the rotation (kept, not editable); no limits: rotation reaches 180 deg
  - name: RightShoulder
    dof: two_dof
    axes: [[0, -1, -0.001], [0, 0.001, -1]]
    rigidity: 3.0
  # LeftToe: leaf toe with a zero-length End Site: its rotation moves nothing (constant in the capture)
  - name: LeftToe
    dof: fixed
  # RightToe: leaf toe with a zero-length End Site: its rotation moves nothing (constant in the capture)
  - name: RightToe
    dof: fixed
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
