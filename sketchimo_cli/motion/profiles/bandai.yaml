# Built-in SketchiMo skeleton profile: Bandai-Namco Research Motion dataset (joint_Root dummy, _L/_R names, 6 channels per joint).
# Derived from bandai_dataset-1_kick_normal_001.bvh (358 frames) with the local rotations of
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
# Bones lie along local +-X in the zero pose (not upright), like LaFAN1. Every joint also has
# position channels; the profile only concerns rotations.
profile: 1
name: bandai
description: "Bandai-Namco Research Motion dataset (joint_Root dummy, _L/_R names, 6 channels per joint)"
detect:
  all_of: [Hips, Spine, Chest, Neck, Head, Shoulder_L, UpperArm_L, LowerArm_L, Hand_L, Shoulder_R, UpperArm_R, LowerArm_R, Hand_R, UpperLeg_L, LowerLeg_L, Foot_L, Toes_L, UpperLeg_R, LowerLeg_R, Foot_R, Toes_R]
joints:
  # LowerLeg_L: swing share 1.0000, total share 0.9996; flexion observed 8.0..50.9 deg; y component observed 8.0..50.9
  - name: LowerLeg_L
    dof: hinge
    axis: [0, 1, 0]
    limits: {y: [-10, 150]}
    rigidity: 1.0
  # LowerLeg_R: swing share 1.0000, total share 0.9996; flexion observed -0.1..101.5 deg; y component observed -0.1..101.4
  - name: LowerLeg_R
    dof: hinge
    axis: [0, 1, 0]
    limits: {y: [-16, 150]}
    rigidity: 1.0
  # LowerArm_L: swing share 1.0000, total share 0.9440; flexion observed 8.7..133.1 deg; y component observed -132.4..-8.6
  - name: LowerArm_L
    dof: hinge
    axis: [0, -1, 0]
    limits: {y: [-150, 10]}
    rigidity: 1.0
  # LowerArm_R: swing share 1.0000, total share 0.9579; flexion observed -0.1..131.9 deg; y component observed -130.0..-0.0
  - name: LowerArm_R
    dof: hinge
    axis: [0, -1, 0]
    limits: {y: [-150, 15]}
    rigidity: 1.0
  # Neck: bone (locked twist axis) [1, 0, 0]; swing share of axis 1 0.840; observed twist -25.3..28.8 deg = 70.1% of the rotation (kept, not editable)
  - name: Neck
    dof: two_dof
    axes: [[0, -0.117, 0.993], [0, -0.993, -0.117]]
    limits: {x: [-41, 58], y: [-46, 45], z: [-53, 38]}
    rigidity: 1.5
  # Shoulder_L: bone (locked twist axis) [1, 0, 0]; swing share of axis 1 0.989; observed twist -100.4..-69.1 deg = 59.2% of the rotation (kept, not editable)
  - name: Shoulder_L
    dof: two_dof
    axes: [[0, -0.998, 0.064], [0, -0.064, -0.998]]
    limits: {x: [-99, -42], y: [-98, -34], z: [-91, -40]}
    rigidity: 3.0
  # Shoulder_R: bone (locked twist axis) [-1, 0, 0]; swing share of axis 1 0.995; observed twist -111.7..-91.6 deg = 64.6% of the rotation (kept, not editable)
  - name: Shoulder_R
    dof: two_dof
    axes: [[0, -0.972, -0.233], [0, -0.233, 0.972]]
    limits: {x: [53, 104], y: [-108, -53], z: [38, 90]}
    rigidity: 3.0
  # joint_Root: dummy root at the origin, rotation constant (Hips carries the motion)
  - name: joint_Root
    dof: fixed
  # Hips: trunk (stiffer)
  - name: Hips
    dof: ball
    rigidity: 2.0
  # Spine: trunk (stiffer)
  - name: Spine
    dof: ball
    rigidity: 2.0
  # Chest: trunk (stiffer)
  - name: Chest
    dof: ball
    rigidity: 2.0
