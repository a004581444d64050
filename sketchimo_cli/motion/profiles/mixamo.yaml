# Built-in SketchiMo skeleton profile: Mixamo rig (mixamorig*: namespace stripped; T-pose, Y up, facing +Z).
# Derived from mixamo_Walk-In-Circle.bvh (753 frames) with the local rotations of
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
# Mixamo fingers do not move in the clip (one held pose): each hand's finger axis is fitted over
# the held curl of all its non-thumb joints 1-3 together, the thumb axis over Thumb1-3.
profile: 1
name: mixamo
description: "Mixamo rig (mixamorig*: namespace stripped; T-pose, Y up, facing +Z)"
detect:
  all_of: [Hips, Spine, Spine1, Spine2, Neck, Head, LeftShoulder, LeftArm, LeftForeArm, LeftHand, RightShoulder, RightArm, RightForeArm, RightHand, LeftUpLeg, LeftLeg, LeftFoot, LeftToeBase, RightUpLeg, RightLeg, RightFoot, RightToeBase]
  any_of: [HeadTop_End, LeftToe_End, RightToe_End, LeftHandIndex1, RightHandIndex1, LeftHandThumb1, RightHandThumb1]
joints:
  # LeftLeg: swing share 0.9995, total share 0.8645; flexion observed 2.3..68.5 deg; x component observed 2.5..68.3
  - name: LeftLeg
    dof: hinge
    axis: [1, -0.005, -0.001]
    limits: {x: [-13, 150]}
    rigidity: 1.0
  # RightLeg: swing share 0.9997, total share 0.7947; flexion observed 2.6..64.8 deg; x component observed 2.7..64.4
  - name: RightLeg
    dof: hinge
    axis: [1, 0.002, 0.028]
    limits: {x: [-13, 150]}
    rigidity: 1.0
  # LeftForeArm: swing share 0.9999, total share 0.3823; flexion observed 3.6..40.3 deg; y component observed -39.7..-3.4
  - name: LeftForeArm
    dof: hinge
    axis: [0, -1, 0.011]
    limits: {y: [-150, 12]}
    rigidity: 1.0
  # RightForeArm: swing share 0.9981, total share 0.2272; flexion observed 0.0..28.4 deg; y component observed -0.6..28.4
  - name: RightForeArm
    dof: hinge
    axis: [0, 1, -0.013]
    limits: {y: [-16, 150]}
    rigidity: 1.0
  # Neck: bone (locked twist axis) [0, 0.962, 0.275]; swing share of axis 1 0.766; observed twist -5.6..0.5 deg = 80.3% of the rotation (kept, not editable)
  - name: Neck
    dof: two_dof
    axes: [[0.882, -0.129, 0.453], [0.471, 0.242, -0.848]]
    limits: {x: [-45, 46], y: [-48, 43], z: [-46, 45]}
    rigidity: 1.5
  # LeftShoulder: bone (locked twist axis) [0.969, -0.246, 0.006]; swing share of axis 1 0.934; observed twist 1.4..5.4 deg = 6.6% of the rotation (kept, not editable)
  - name: LeftShoulder
    dof: two_dof
    axes: [[0.148, 0.602, 0.785], [-0.197, -0.76, 0.62]]
    limits: {x: [-24, 27], y: [-34, 17], z: [-36, 15]}
    rigidity: 3.0
  # RightShoulder: bone (locked twist axis) [-0.969, -0.246, -0.006]; swing share of axis 1 0.978; observed twist -3.7..-0.3 deg = 1.3% of the rotation (kept, not editable)
  - name: RightShoulder
    dof: two_dof
    axes: [[0.035, -0.112, -0.993], [0.244, -0.963, 0.117]]
    limits: {x: [-24, 27], y: [-22, 29], z: [-6, 45]}
    rigidity: 3.0
  # LeftHandIndex1: swing share 0.2247, total share 0.2252 (group fit over 12 joints: swing 0.9884); flexion observed 2.5..2.5 deg; z component observed -1.6..-1.6
  - name: LeftHandIndex1
    dof: hinge
    axis: [0, 0.175, -0.985]
    limits: {z: [-99, 14]}
    rigidity: 1.0
  # LeftHandIndex2: swing share 0.9919, total share 0.9848 (group fit over 12 joints: swing 0.9884); flexion observed 38.2..38.2 deg; z component observed -38.3..-38.3
  - name: LeftHandIndex2
    dof: hinge
    axis: [0, 0.175, -0.985]
    limits: {z: [-99, 10]}
    rigidity: 1.0
  # LeftHandIndex3: swing share 0.7987, total share 0.5103 (group fit over 12 joints: swing 0.9884); flexion observed 5.7..5.7 deg; z component observed -6.1..-6.1
  - name: LeftHandIndex3
    dof: hinge
    axis: [0, 0.175, -0.985]
    limits: {z: [-99, 10]}
    rigidity: 1.0
  # LeftHandMiddle1: swing share 0.9711, total share 0.9688 (group fit over 12 joints: swing 0.9884); flexion observed 17.7..17.7 deg; z component observed -16.9..-16.9
  - name: LeftHandMiddle1
    dof: hinge
    axis: [0, 0.175, -0.985]
    limits: {z: [-99, 10]}
    rigidity: 1.0
  # LeftHandMiddle2: swing share 0.9959, total share 0.9730 (group fit over 12 joints: swing 0.9884); flexion observed 39.2..39.2 deg; z component observed -39.2..-39.2
  - name: LeftHandMiddle2
    dof: hinge
    axis: [0, 0.175, -0.985]
    limits: {z: [-99, 10]}
    rigidity: 1.0
  # LeftHandMiddle3: swing share 0.9917, total share 0.5913 (group fit over 12 joints: swing 0.9884); flexion observed 7.1..7.1 deg; z component observed -7.1..-7.1
  - name: LeftHandMiddle3
    dof: hinge
    axis: [0, 0.175, -0.985]
    limits: {z: [-99, 10]}
    rigidity: 1.0
  # LeftHandRing1: swing share 0.9912, total share 0.9876 (group fit over 12 joints: swing 0.9884); flexion observed 30.0..30.0 deg; z component observed -28.9..-28.9
  - name: LeftHandRing1
    dof: hinge
    axis: [0, 0.175, -0.985]
    limits: {z: [-99, 10]}
    rigidity: 1.0
  # LeftHandRing2: swing share 0.9988, total share 0.9652 (group fit over 12 joints: swing 0.9884); flexion observed 36.0..36.0 deg; z component observed -35.9..-35.9
  - name: LeftHandRing2
    dof: hinge
    axis: [0, 0.175, -0.985]
    limits: {z: [-99, 10]}
    rigidity: 1.0
  # LeftHandRing3: swing share 0.9924, total share 0.7817 (group fit over 12 joints: swing 0.9884); flexion observed 11.5..11.5 deg; z component observed -11.5..-11.5
  - name: LeftHandRing3
    dof: hinge
    axis: [0, 0.175, -0.985]
    limits: {z: [-99, 10]}
    rigidity: 1.0
  # LeftHandPinky1: swing share 0.9954, total share 0.9924 (group fit over 12 joints: swing 0.9884); flexion observed 31.6..31.6 deg; z component observed -30.7..-30.7
  - name: LeftHandPinky1
    dof: hinge
    axis: [0, 0.175, -0.985]
    limits: {z: [-99, 10]}
    rigidity: 1.0
  # LeftHandPinky2: swing share 0.9981, total share 0.9516 (group fit over 12 joints: swing 0.9884); flexion observed 35.8..35.8 deg; z component observed -35.5..-35.5
  - name: LeftHandPinky2
    dof: hinge
    axis: [0, 0.175, -0.985]
    limits: {z: [-99, 10]}
    rigidity: 1.0
  # LeftHandPinky3: swing share 0.7373, total share 0.3720 (group fit over 12 joints: swing 0.9884); flexion observed 7.5..7.5 deg; z component observed -7.1..-7.1
  - name: LeftHandPinky3
    dof: hinge
    axis: [0, 0.175, -0.985]
    limits: {z: [-99, 10]}
    rigidity: 1.0
  # LeftHandThumb1: swing share 0.8964, total share 0.1107 (group fit over 3 joints: swing 0.9392); flexion observed 17.0..17.0 deg; y component observed -7.3..-7.3
  - name: LeftHandThumb1
    dof: hinge
    axis: [0.163, 0.824, 0.542]
    limits: {y: [-25, 58]}
    rigidity: 1.0
  # LeftHandThumb2: swing share 0.9933, total share 0.9933 (group fit over 3 joints: swing 0.9392); flexion observed 23.9..23.9 deg; y component observed 20.6..20.6
  - name: LeftHandThumb2
    dof: hinge
    axis: [0.163, 0.824, 0.542]
    limits: {y: [-25, 58]}
    rigidity: 1.0
  # LeftHandThumb3: swing share 0.8059, total share 0.8056 (group fit over 3 joints: swing 0.9392); flexion observed -10.2..-10.2 deg; y component observed -10.2..-10.2
  - name: LeftHandThumb3
    dof: hinge
    axis: [0.163, 0.824, 0.542]
    limits: {y: [-26, 58]}
    rigidity: 1.0
  # RightHandIndex1: swing share 0.9864, total share 0.9829 (group fit over 12 joints: swing 0.9890); flexion observed 29.8..29.8 deg; z component observed 29.1..29.1
  - name: RightHandIndex1
    dof: hinge
    axis: [0, -0.122, 0.992]
    limits: {z: [-10, 100]}
    rigidity: 1.0
  # RightHandIndex2: swing share 0.9915, total share 0.9756 (group fit over 12 joints: swing 0.9890); flexion observed 16.9..16.9 deg; z component observed 16.9..16.9
  - name: RightHandIndex2
    dof: hinge
    axis: [0, -0.122, 0.992]
    limits: {z: [-10, 100]}
    rigidity: 1.0
  # RightHandIndex3: swing share 0.9194, total share 0.7633 (group fit over 12 joints: swing 0.9890); flexion observed 11.0..11.0 deg; z component observed 11.3..11.3
  - name: RightHandIndex3
    dof: hinge
    axis: [0, -0.122, 0.992]
    limits: {z: [-10, 100]}
    rigidity: 1.0
  # RightHandMiddle1: swing share 0.9958, total share 0.9926 (group fit over 12 joints: swing 0.9890); flexion observed 40.8..40.8 deg; z component observed 40.1..40.1
  - name: RightHandMiddle1
    dof: hinge
    axis: [0, -0.122, 0.992]
    limits: {z: [-10, 100]}
    rigidity: 1.0
  # RightHandMiddle2: swing share 0.9919, total share 0.9225 (group fit over 12 joints: swing 0.9890); flexion observed 17.9..17.9 deg; z component observed 17.9..17.9
  - name: RightHandMiddle2
    dof: hinge
    axis: [0, -0.122, 0.992]
    limits: {z: [-10, 100]}
    rigidity: 1.0
  # RightHandMiddle3: swing share 0.8616, total share 0.6595 (group fit over 12 joints: swing 0.9890); flexion observed 12.4..12.4 deg; z component observed 12.7..12.7
  - name: RightHandMiddle3
    dof: hinge
    axis: [0, -0.122, 0.992]
    limits: {z: [-10, 100]}
    rigidity: 1.0
  # RightHandRing1: swing share 0.9975, total share 0.9929 (group fit over 12 joints: swing 0.9890); flexion observed 52.6..52.6 deg; z component observed 51.7..51.7
  - name: RightHandRing1
    dof: hinge
    axis: [0, -0.122, 0.992]
    limits: {z: [-10, 100]}
    rigidity: 1.0
  # RightHandRing2: swing share 0.9960, total share 0.8526 (group fit over 12 joints: swing 0.9890); flexion observed 14.6..14.6 deg; z component observed 14.7..14.7
  - name: RightHandRing2
    dof: hinge
    axis: [0, -0.122, 0.992]
    limits: {z: [-10, 100]}
    rigidity: 1.0
  # RightHandRing3: swing share 0.7828, total share 0.5968 (group fit over 12 joints: swing 0.9890); flexion observed 12.7..12.7 deg; z component observed 13.1..13.1
  - name: RightHandRing3
    dof: hinge
    axis: [0, -0.122, 0.992]
    limits: {z: [-10, 100]}
    rigidity: 1.0
  # RightHandPinky1: swing share 0.9989, total share 0.9955 (group fit over 12 joints: swing 0.9890); flexion observed 60.5..60.5 deg; z component observed 60.0..60.0
  - name: RightHandPinky1
    dof: hinge
    axis: [0, -0.122, 0.992]
    limits: {z: [-10, 100]}
    rigidity: 1.0
  # RightHandPinky2: swing share 0.9946, total share 0.7577 (group fit over 12 joints: swing 0.9890); flexion observed 14.4..14.4 deg; z component observed 14.3..14.3
  - name: RightHandPinky2
    dof: hinge
    axis: [0, -0.122, 0.992]
    limits: {z: [-10, 100]}
    rigidity: 1.0
  # RightHandPinky3: swing share 0.9971, total share 0.5933 (group fit over 12 joints: swing 0.9890); flexion observed 12.8..12.8 deg; z component observed 12.8..12.8
  - name: RightHandPinky3
    dof: hinge
    axis: [0, -0.122, 0.992]
    limits: {z: [-10, 100]}
    rigidity: 1.0
  # RightHandThumb1: swing share 0.9567, total share 0.9480 (group fit over 3 joints: swing 0.9678); flexion observed 16.2..16.2 deg; y component observed -15.8..-15.8
  - name: RightHandThumb1
    dof: hinge
    axis: [0.275, -0.875, -0.398]
    limits: {y: [-62, 27]}
    rigidity: 1.0
  # RightHandThumb2: swing share 0.9785, total share 0.9762 (group fit over 3 joints: swing 0.9678); flexion observed 21.0..21.0 deg; y component observed -18.0..-18.0
  - name: RightHandThumb2
    dof: hinge
    axis: [0.275, -0.875, -0.398]
    limits: {y: [-62, 27]}
    rigidity: 1.0
  # RightHandThumb3: swing share 0.9160, total share 0.9161 (group fit over 3 joints: swing 0.9678); flexion observed -5.6..-5.6 deg; y component observed 5.2..5.2
  - name: RightHandThumb3
    dof: hinge
    axis: [0.275, -0.875, -0.398]
    limits: {y: [-62, 27]}
    rigidity: 1.0
  # HeadTop_End: leaf end joint: its rotation moves only its End Site
  - name: HeadTop_End
    dof: fixed
  # LeftToe_End: leaf end joint: its rotation moves only its End Site
  - name: LeftToe_End
    dof: fixed
  # RightToe_End: leaf end joint: its rotation moves only its End Site
  - name: RightToe_End
    dof: fixed
  # LeftHandIndex4: leaf end joint: its rotation moves only its End Site
  - name: LeftHandIndex4
    dof: fixed
  # LeftHandMiddle4: leaf end joint: its rotation moves only its End Site
  - name: LeftHandMiddle4
    dof: fixed
  # LeftHandRing4: leaf end joint: its rotation moves only its End Site
  - name: LeftHandRing4
    dof: fixed
  # LeftHandPinky4: leaf end joint: its rotation moves only its End Site
  - name: LeftHandPinky4
    dof: fixed
  # LeftHandThumb4: leaf end joint: its rotation moves only its End Site
  - name: LeftHandThumb4
    dof: fixed
  # RightHandIndex4: leaf end joint: its rotation moves only its End Site
  - name: RightHandIndex4
    dof: fixed
  # RightHandMiddle4: leaf end joint: its rotation moves only its End Site
  - name: RightHandMiddle4
    dof: fixed
  # RightHandRing4: leaf end joint: its rotation moves only its End Site
  - name: RightHandRing4
    dof: fixed
  # RightHandPinky4: leaf end joint: its rotation moves only its End Site
  - name: RightHandPinky4
    dof: fixed
  # RightHandThumb4: leaf end joint: its rotation moves only its End Site
  - name: RightHandThumb4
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
