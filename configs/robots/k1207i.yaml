# Robotics Research Corporation K-1207i, the 7-DOF arm of the hardware experiment of
# English & Maciejewski 1998 (section VI-C, poses (48)-(49), Figs. 9-12), in ftqp's DH format.
#
# KINEMATICS (published): the project notes shared/reference/k1207i.md, i.e. the product-of-exponentials data
#   of rpiRobotics/ik-geo matlab/+hardcoded_IK_setups/RRC_fixed_q6.m (inches) rewritten as standard
#   DH. Lengths are inches * 0.0254 (exact); theta offsets are 0. Frame 0: z0 = joint-1 axis,
#   origin on that axis 20 in before the joint-2 common normal (PoE p01 = 0); frame 7 = the tool
#   point, 7 in along axis 7 (PoE p7T). Checked: tool point and approach axis of this file (loaded
#   by ftqp / MuJoCo) equal the PoE ones to 1e-15 over 1000 random configurations.
#
# FRAME 0 = WORLD = THE PAPER'S "BASE FRAME". The hand poses (48)/(49) are used exactly as printed,
#   in frame-0 coordinates: R = [[0,0,-1],[0,1,0],[1,0,0]], p = (-0.678, 0.60, 0.65) m ->
#   (-0.678, 0, 0.65) m, hand frame = DH frame 7. Gravity is -x0: joint 1's axis (z0) is then
#   horizontal, the path (-y0) is horizontal and the approach axis of (48)-(49) (-x0) points down.
#   Joint 2's axis z1 = (sin q1, -cos q1, 0) is vertical at q1 = -90 or +90 deg: the Fig. 9
#   mechanism (zero joint-2 gravity torque, whatever the outboard joints do).
#   Verified: the whole line is tracked with q1 = -90 deg fixed (joint 2 vertical) at 11 points,
#   at least 16 deg inside every limit; at (48) q (deg) = (-90, 111.0, 136.3, 92.7, -92.6, 46.3, -17.2).
#
# MASS PROPERTIES (approximate, NOT published for the K-1207i): the K-1607 module data
#   ("Robotics Research Corporation K-1607 Mass, CG & Inertia Data", Jan 15 1990, as recorded in
#   Stephen Leake's SAL, sal-math_float_rrc_k1607_nominal.adb), scaled to the K-1207i:
#   * s = 21.5 / 27 = 0.796296 (K-1207i / K-1607 upper-arm and forearm lengths d3, d5);
#     geometric similarity: masses * s^3 (0.504922), COM offsets * s, inertias * s^5 (0.320165).
#   * units: lb * 0.45359237 -> kg; lbf in s^2 * 0.112985 -> kg m^2 (4.44822 N * 0.0254 m).
#     SAL converts inertias with 0.011521 = 0.112985 / 9.80665, which is not a unit conversion:
#     with it the 29 kg, 27 in long J3 roll module would have a 2.4 cm radius of gyration about its
#     axis (a solid cylinder 6.7 cm across, denser than steel); with 0.112985 it is 7.4 cm
#     (a cylinder about 21 cm across), plausible. 0.112985 is used.
#   * module -> link (as SAL; "clevis" = the fork on the inboard link, "case" = the housing that
#     turns with the pitch joint; roll modules were weighed unbroken, SAL puts each on the link
#     inboard of its joint, COM on the roll axis):
#       link 1 = J2 clevis; link 2 = J2 case + J3 roll; link 3 = J4 clevis;
#       link 4 = J4 case + J5 roll; link 5 = J6 clevis; link 6 = J6 case less 0.5 kg (K-1607);
#       link 7 = that 0.5 kg (SAL's tool-plate stand-in), at the wrist point on axis 7.
#     K-1607 (kg) -> K-1207i (kg): J2 clevis 24.04 -> 12.14, J2 case 30.62 -> 15.46,
#     J3 roll 29.03 -> 14.66, J4 clevis 8.62 -> 4.35, J4 case 11.34 -> 5.73, J5 roll 11.57 -> 5.84,
#     J6 clevis 3.40 -> 1.72, J6 case 6.53 -> 3.30, tool plate 0.50 -> 0.25; moving total
#     125.6 -> 63.4 kg.
#   * frames (the K-1607 uses Craig / modified DH): SAL gives every module in a frame tied to a
#     geometric feature that both arms share, and both arms' DH frames correspond index by index
#     (same twist signs alpha_i = +-90; same offset signs a_i, except a_1 = 0 on the K-1607 and
#     +4 in here). Features: C_i = on axis i at the foot of the common normal to axis i+1, z along
#     axis i, x along that normal (= Craig frame i; C_7 = on axis 7 at the normal from axis 6);
#     S_i = standard DH frame i (on axis i+1). Clevis data are in C_i rotated -90 deg about x
#     (SAL's Minus_Half_Pi_X), case data in C_i, roll modules in S_i (SAL's pose (A_i,0,0),
#     Rot_x(-90) = S_i). Each module is put in the same feature frame of the K-1207i with its
#     offsets * s, then expressed in standard frame i with C_i = S_i * Rot_x(-alpha_i) Trans_x(-a_i)
#     (C_7 additionally -d_7 along z), and the modules of a link are combined (parallel axes).
#     This transfer code, run at s = 1 on the K-1607 geometry, reproduces SAL's own placement
#     (world COMs and inertias at random q) to 1e-15.
#   * the data give principal moments only; as SAL, principal axes = module data axes.
#   * distal Izz of the roll modules (J1 4.1, J3 0.8, J7 0.014 lbf in s^2; J5 missing - SAL
#     re-uses J3's 0.8, apparently a slip - estimated 0.8 * 0.15/1.4 = 0.086 from the J5/J3 roll
#     Izz ratio) belongs to the link the roll joint drives; SAL adds it to one moment only, which
#     breaks the triangle inequality (J2 clevis: 5.7 + 3.6 < 5.5 + 4.1). Here it is a massless thin
#     disk: Izz about the roll axis, Izz/2 about the two perpendicular axes (a small double count).
#   Not modelled: base, J1 roll housing (its turning part is symmetric about axis 1: no torque),
#   cables, tool / gripper / payload, motor armature (ftqp default 0, as the paper).
#
# JOINT LIMITS: not published (the paper's ref. [23], the first author's thesis, has them).
#   Chosen: roll joints (1, 3, 5, 7) +-175 deg, pitch joints (2, 4, 6) +-160 deg.
#
# JOINT VELOCITY LIMITS: not published either (shared/reference/k1207i.md and the SAL K-1607 file
#   give none). Chosen: 1 rad/s (57 deg/s) for every joint, the joint-rate bound the paper itself
#   uses (Fig. 8, "the joint-rate norm not exceed one radian/s"), here per joint. These are the
#   default rate caps of a run (`velocity_limit` per joint); the paper's Figs. 9-12 trajectories stay
#   below them uncapped (peak 0.90 rad/s, joint w3, at T = 3.25 s).
name: k1207i
description: >-
  Robotics Research K-1207i (English & Maciejewski 1998, sec. VI-C). Published kinematics
  (standard DH from the ik-geo product of exponentials); mass properties scaled from the
  K-1607 module data (approximate); joint limits and gravity direction chosen (see assumptions).
assumptions:
  - "Frame 0 (= MuJoCo world) is the paper's base frame: poses (48)-(49) are used as printed in frame-0 coordinates; the hand frame is DH frame 7 (theta_7 offset 0); a different hand x-axis convention would only shift q7 by a constant."
  - "Gravity is -9.81 m/s^2 along x0: joint 1's axis horizontal, the path (-y0) horizontal, the approach axis of (48)-(49) pointing down; joint 2's axis is vertical at q1 = -90 or +90 deg (the Fig. 9 mechanism). The sign is not fixed by the paper's text; +x0 would put the hand above the joint-1 axis pointing up."
  - "The tool point is the origin of DH frame 7 (7 in along axis 7 from the wrist); no tool or payload mass."
  - "Joint limits are not published: roll joints +-175 deg, pitch joints +-160 deg chosen; the whole line (48)->(49) is tracked with joint 2 vertical at least 16 deg inside them."
  - "Joint velocity limits are not published: 1 rad/s per joint chosen (the paper's own Fig. 8 joint-rate bound); the uncapped Figs. 9-12 runs peak at 0.90 rad/s."
  - "Mass properties are the K-1607 module data (RRC, Jan 1990, via SAL) scaled by geometric similarity with s = 21.5/27 (upper-arm/forearm length ratio): mass * s^3, COM offsets * s, inertia * s^5. One factor for every module, although the shoulder (4/5.625 = 0.71) and wrist (3.325/3.125 = 1.06) offsets scale differently. With mass proportional to s instead, all gravity torques would be 1.58 times larger; where joint 2's torque vanishes does not change."
  - "Units: lb * 0.45359237 = kg; lbf in s^2 * 0.112985 = kg m^2 (SAL's 0.011521 = 0.112985/g is not used: it gives implausibly small radii of gyration)."
  - "Module-to-link mapping as SAL: link 1 = J2 clevis, link 2 = J2 case + J3 roll module, link 3 = J4 clevis, link 4 = J4 case + J5 roll module, link 5 = J6 clevis, link 6 = J6 case less 0.5 kg (K-1607), link 7 = that 0.5 kg at the wrist point on axis 7 (SAL's stand-in for the tool plate)."
  - "COM positions: each module keeps SAL's placement relative to the same geometric feature frame (on axis i at the common normal to axis i+1, or standard frame i on axis i+1), offsets scaled by s, then re-expressed in the K-1207i standard DH frame i (Craig -> standard conversion C_i = S_i Rot_x(-alpha_i) Trans_x(-a_i))."
  - "Principal inertia axes are the module data axes (products of inertia zero in those frames), as in SAL."
  - "Distal Izz of the roll modules J1, J3, J7 (and J5, not in the data: estimated 0.8 * 0.15/1.4 lbf in s^2) added to the driven link as a massless thin disk (Izz about the roll axis, Izz/2 about the perpendicular axes) to keep every inertia physical."
  - "Not modelled: base, J1 roll housing, cables, motor armature."
sources:
  - "English & Maciejewski, Fault Tolerance for Kinematically Redundant Manipulators: Anticipating Free-Swinging Joint Failures, IEEE T-RA 14(4), 1998, sec. VI-C (poses (48), (49), Figs. 9-12)."
  - "rpiRobotics/ik-geo, matlab/+hardcoded_IK_setups/RRC_fixed_q6.m (product-of-exponentials kinematics, inches), via the project notes shared/reference/k1207i.md (standard DH table)."
  - "Stephen Leake, SAL (Ada library), sal-math_float_rrc_k1607_nominal.adb, citing Robotics Research Corporation K-1607 Mass, CG & Inertia Data, January 15 1990 (module masses, CGs, principal inertias, frames)."
gravity: [-9.81, 0.0, 0.0]
joints:
  # joint 1: shoulder roll; link 1 = J2 pitch clevis (+ J1 roll distal Izz)
  - name: s1
    type: revolute
    a: 0.1016   # 4 in
    alpha: 1.5707963267948966   # +90 deg
    d: 0.508   # 20 in
    theta: 0.0
    limits: [-3.054326, 3.054326]   # +-175 deg (chosen, not published)
    velocity_limit: 1.0   # rad/s (chosen, not published)
    link: {mass: 12.1385, com: [-0.1016, 0.03843, 0.02023],
           inertia: [0.280347, 0.347268, 0.204382, 0.0, 0.0, 0.0]}
  # joint 2: shoulder pitch; link 2 = J2 pitch case + J3 roll module
  - name: s2
    type: revolute
    a: -0.1016   # -4 in
    alpha: -1.5707963267948966   # -90 deg
    d: 0.0   # 0 in
    theta: 0.0
    limits: [-2.792527, 2.792527]   # +-160 deg (chosen, not published)
    velocity_limit: 1.0   # rad/s (chosen, not published)
    link: {mass: 30.1173, com: [0.04488, -0.01246, 0.13458],
           inertia: [0.823769, 0.855161, 0.188569, 0.0159682, 0.170993, -0.0474623]}
  # joint 3: upper-arm roll; link 3 = J4 pitch clevis (+ J3 roll distal Izz)
  - name: e1
    type: revolute
    a: -0.085725   # -3.375 in
    alpha: 1.5707963267948966   # +90 deg
    d: 0.5461   # 21.5 in
    theta: 0.0
    limits: [-3.054326, 3.054326]   # +-175 deg (chosen, not published)
    velocity_limit: 1.0   # rad/s (chosen, not published)
    link: {mass: 4.3515, com: [0.11606, 0.0182, 0.01011],
           inertia: [0.0542606, 0.0759649, 0.0484728, 0.0, 0.0, 0.0]}
  # joint 4: elbow pitch; link 4 = J4 pitch case + J5 roll module
  - name: e2
    type: revolute
    a: 0.085725   # 3.375 in
    alpha: -1.5707963267948966   # -90 deg
    d: 0.0   # 0 in
    theta: 0.0
    limits: [-2.792527, 2.792527]   # +-160 deg (chosen, not published)
    velocity_limit: 1.0   # rad/s (chosen, not published)
    link: {mass: 11.5659, com: [-0.02992, -0.00751, 0.1199],
           inertia: [0.248401, 0.255404, 0.0600623, -0.00265089, -0.0379961, -0.00953598]}
  # joint 5: forearm roll; link 5 = J6 pitch clevis (+ J5 roll distal Izz, estimated)
  - name: w1
    type: revolute
    a: -0.084455   # -3.325 in
    alpha: 1.5707963267948966   # +90 deg
    d: 0.5461   # 21.5 in
    theta: 0.0
    limits: [-3.054326, 3.054326]   # +-175 deg (chosen, not published)
    velocity_limit: 1.0   # rad/s (chosen, not published)
    link: {mass: 1.7177, com: [0.1067, 0.01416, 0.00809],
           inertia: [0.0134876, 0.0172084, 0.011679, 0.0, 0.0, 0.0]}
  # joint 6: wrist pitch; link 6 = J6 pitch case (less the part moved to link 7)
  - name: w2
    type: revolute
    a: 0.084455   # 3.325 in
    alpha: -1.5707963267948966   # -90 deg
    d: 0.0   # 0 in
    theta: 0.0
    limits: [-2.792527, 2.792527]   # +-160 deg (chosen, not published)
    velocity_limit: 1.0   # rad/s (chosen, not published)
    link: {mass: 3.2975, com: [-0.05412, -0.00405, 0.00708],
           inertia: [0.0209808, 0.0224277, 0.0159165, 0.0, 0.0, 0.0]}
  # joint 7: tool roll; link 7 = tool plate (SAL's 0.5 kg) + J7 roll distal Izz
  - name: w3
    type: revolute
    a: 0.0   # 0 in
    alpha: 0.0
    d: 0.1778   # 7 in
    theta: 0.0
    limits: [-3.054326, 3.054326]   # +-175 deg (chosen, not published)
    velocity_limit: 1.0   # rad/s (chosen, not published)
    link: {mass: 0.2525, com: [0.0, 0.0, -0.1778],
           inertia: [0.0002532165, 0.0002532165, 0.000506433, 0.0, 0.0, 0.0]}
# Tool point = origin of DH frame 7 (7 in along axis 7 from the wrist, the PoE p7T).
end_effector: {pos: [0.0, 0.0, 0.0]}
