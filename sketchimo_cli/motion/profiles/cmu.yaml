# Built-in SketchiMo skeleton profile: CMU mocap, cgspeed BVH conversion (31 joints, LHipJoint/LowerBack/Neck1).
# Derived from cmu_01_01.bvh (2752 frames) with the local rotations of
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
profile: 1
name: cmu
description: "CMU mocap, cgspeed BVH conversion (31 joints, LHipJoint/LowerBack/Neck1)"
detect:
  all_of: [Hips, LHipJoint, RHipJoint, LeftUpLeg, LeftLeg, LeftFoot, LeftToeBase, RightUpLeg, RightLeg, RightFoot, RightToeBase, LowerBack, Spine, Spine1, Neck1, Head, LeftArm, LeftForeArm, LeftHand, RightArm, RightForeArm, RightHand]
joints:
  # LeftLeg: swing share 1.0000, total share 1.0000; flexion observed 0.0..88.0 deg; x component observed 0.0..82.7
  - name: LeftLeg
    dof: hinge
    axis: [0.94, 0.342, 0]
    limits: {x: [-15, 141]}
    rigidity: 1.0
  # RightLeg: swing share 1.0000, total share 1.0000; flexion observed 0.0..88.3 deg; x component observed 0.0..83.0
  - name: RightLeg
    dof: hinge
    axis: [0.94, -0.342, 0]
    limits: {x: [-15, 141]}
    rigidity: 1.0
  # LeftForeArm: swing share 1.0000, total share 1.0000; flexion observed 0.0..139.3 deg; y component observed -120.6..0.0
  - name: LeftForeArm
    dof: hinge
    axis: [0, -0.866, 0.5]
    limits: {y: [-136, 15]}
    rigidity: 1.0
  # RightForeArm: swing share 1.0000, total share 1.0000; flexion observed 0.0..128.1 deg; y component observed 0.0..110.9
  - name: RightForeArm
    dof: hinge
    axis: [0, 0.866, -0.5]
    limits: {y: [-15, 130]}
    rigidity: 1.0
  # Neck: bone (locked twist axis) [-0.031, 0.995, 0.098]; swing share of axis 1 0.899; observed twist -24.7..8.1 deg = 24.2% of the rotation (kept, not editable)
  - name: Neck
    dof: two_dof
    axes: [[-0.877, 0.02, -0.481], [-0.48, -0.101, 0.871]]
    limits: {x: [-55, 36], y: [-48, 43], z: [-51, 41]}
    rigidity: 1.5
  # Neck1: bone (locked twist axis) [0.059, 0.996, -0.07]; swing share of axis 1 0.653; observed twist -39.1..12.4 deg = 38.8% of the rotation (kept, not editable)
  - name: Neck1
    dof: two_dof
    axes: [[-0.95, 0.034, -0.31], [-0.306, 0.085, 0.948]]
    limits: {x: [-52, 51], y: [-52, 42], z: [-44, 51]}
    rigidity: 1.5
  # LeftShoulder: bone (locked twist axis) [0.938, 0.335, -0.087]; no swing observed; axes = coordinate axis most perpendicular to the bone, and bone x it; observed twist 0.0..0.0 deg = 0.0% of the rotation (kept, not editable)
  - name: LeftShoulder
    dof: two_dof
    axes: [[0.082, 0.029, 0.996], [0.336, -0.942, 0]]
    limits: {x: [-25, 25], y: [-25, 25], z: [-25, 25]}
    rigidity: 3.0
  # RightShoulder: bone (locked twist axis) [-0.91, 0.398, -0.117]; no swing observed; axes = coordinate axis most perpendicular to the bone, and bone x it; observed twist 0.0..0.0 deg = 0.0% of the rotation (kept, not editable)
  - name: RightShoulder
    dof: two_dof
    axes: [[-0.107, 0.047, 0.993], [0.401, 0.916, 0]]
    limits: {x: [-25, 25], y: [-25, 25], z: [-25, 25]}
    rigidity: 3.0
  # LFingers: swing share 1.0000, total share 1.0000; flexion observed 0.0..7.1 deg; z component observed -7.1..0.0
  - name: LFingers
    dof: hinge
    axis: [0, 0, -1]
    limits: {z: [-100, 15]}
    rigidity: 1.0
  # RFingers: swing share 1.0000, total share 1.0000; flexion observed 0.0..7.1 deg; z component observed 0.0..7.1
  - name: RFingers
    dof: hinge
    axis: [0, 0, 1]
    limits: {z: [-15, 100]}
    rigidity: 1.0
  # LThumb: swing share 0.9138, total share 0.9154; flexion observed -5.5..31.0 deg; y component observed -5.7..31.0
  - name: LThumb
    dof: hinge
    axis: [-0.006, 1, 0.006]
    limits: {y: [-30, 70]}
    rigidity: 1.0
  # RThumb: swing share 0.9947, total share 0.9925; flexion observed 0.0..65.8 deg; y component observed -65.3..0.0
  - name: RThumb
    dof: hinge
    axis: [0.096, -0.991, 0.096]
    limits: {y: [-81, 30]}
    rigidity: 1.0
  # LHipJoint: zero-length hip dummy, rotation constant 0 in the capture
  - name: LHipJoint
    dof: fixed
  # RHipJoint: zero-length hip dummy, rotation constant 0 in the capture
  - name: RHipJoint
    dof: fixed
  # Hips: trunk (stiffer)
  - name: Hips
    dof: ball
    rigidity: 2.0
  # LowerBack: trunk (stiffer)
  - name: LowerBack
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
