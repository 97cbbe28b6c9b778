# The SO-101 (The Robot Studio / Hugging Face LeRobot), follower arm: five STS3215 joints and a one-jaw gripper.
# Derived from TheRobotStudio/SO-ARM100 Simulation/SO101/so101_new_calib.urdf (kept beside this file as
# so101.urdf, its meshes left out; docs/arms.md gives the derivation, tests/kinematics/test_so101_urdf.py checks
# this model against PyBullet's forward kinematics of that URDF). Joint names, limits and zeros are the URDF's
# ("new calibration": every joint's zero in the middle of its range, which puts the arm in the RX200's home
# shape: upper arm up, forearm and gripper level in front).
#
# Frame (the seed's): origin on the desk under the shoulder_pan axis (the URDF's base_link origin is the
# base's underside; the pan axis stands 38.84 mm in front of it), +x right, +y forward, +z up. A URDF vector
# (a, b, c) is (-b, a, c) here. Signs: the seed's (waist about +z, positive shoulder tilts the arm forward,
# positive elbow and wrist raise the forearm and the gripper, roll about +y); the model angle is the URDF
# angle times the servo section's `sign` (pan -1, lift +1, elbow -1, wrist_flex -1, wrist_roll -1).
name: so101
joint_names: [shoulder_pan, shoulder_lift, elbow_flex, wrist_flex, wrist_roll]
# home pose of the gripper frame: the URDF's gripper_frame_link, 98 mm past the wrist roll servo. Its point
# lies on the fixed jaw's inner face at the fingertips, 7.9 mm off the roll axis; its x column (the axis the
# moving jaw closes along) is the URDF frame's x, a turn of 90 deg + 2.79 deg (the URDF's wrist_roll pitch, 0.0486795 rad) about the approach axis y
M:
- [-0.0486603, 0.0, 0.9988154, 0.000009]
- [0.0, 1.0, 0.0, 0.352526]
- [-0.9988154, 0.0, -0.0486603, 0.22647]
- [0.0, 0.0, 0.0, 1.0]
# screw axes S_i = (w_i, v_i), v_i = -w_i x q_i: one COLUMN per joint, rows wx wy wz vx vy vz (the URDF's
# axes idealised: their 1e-5 components come from its rounding of pi/2 to 1.5708)
S:
- [0.0, -1.0, 1.0, 1.0, 0.0]
- [0.0, 0.0, 0.0, 0.0, 1.0]
- [1.0, 0.0, 0.0, 0.0, 0.0]
- [0.0, 0.0, 0.0, 0.0, -0.23437]
- [0.0, -0.1166, 0.22917, 0.23437, 0.0]
- [0.0, 0.030399, -0.058399, -0.193299, 0.000177]
# the URDF's joint origins at home (the pitch axes' points taken in the arm's mid-plane x = 0; the URDF has
# them 18.3 mm to the left, on the same axes)
joint_points:
- [0.0, 0.0, 0.0624]
- [0.0, 0.030399, 0.1166]
- [0.0, 0.058399, 0.22917]
- [0.0, 0.193299, 0.23437]
- [0.000177, 0.254399, 0.23437]
# the gripper point is off the roll axis and the upper arm's 28 mm forward step is not the seed's l2 layout
# for a roll at the gripper point: damped least squares on the shared forward kinematics
ik_solver: numeric
# the URDF's limits (rad: pan 1.91986, lift 1.74533, elbow 1.69, wrist_flex 1.65806, roll -2.74385..2.84121),
# in the seed's signs (the roll's range mirrored)
joint_limits_deg:
- [-109.999875, 109.999875]
- [-100.000043, 100.000043]
- [-96.829867, 96.829867]
- [-94.99984, 94.99984]
- [-162.789342, 157.211025]
# the STS3215 turns at about 0.222 s / 60 deg unloaded at 7.4 V (4.7 rad/s); armbt moves it at pi rad/s and
# ramps in 0.25 s, as the RX200
velocity_limits: [3.141592653589793, 3.141592653589793, 3.141592653589793, 3.141592653589793, 3.141592653589793]
accel_limits: [12.566370614359172, 12.566370614359172, 12.566370614359172, 12.566370614359172, 12.566370614359172]
# the twin's servo force caps, N m: the STS3215's stall torque at 7.4 V (19.5 kg cm)
torque_limits: [1.91, 1.91, 1.91, 1.91, 1.91]
# one moving jaw: the fixed jaw's inner face is the gripper frame's y-z plane (through the gripper point), the
# moving jaw closes onto it from -x. opening = the gap between the jaws' tips, m; by_angle: the gap at URDF
# `gripper` angles (rad; -0.1745 closed hard, 1.745 the published upper limit) measured on the published
# meshes. armbt opens it to 60 mm (0.65 rad), enough for a 38 mm cube with room for the approach
gripper:
  jaws: 1
  # the fixed jaw comes down this far from the block's face (room for the arm's errors); the moving jaw then
  # pushes the block over to it
  fixed_jaw_gap: 0.006
  # the opening is the gap between the jaws' faces: a block held square reads its own edge
  reading: 0.0
  min_opening: 0.0
  max_opening: 0.060
  by_angle:
  - [-0.1745, 0.0019]
  - [0.0, 0.0158]
  - [0.3, 0.0342]
  - [0.6, 0.0502]
  - [0.65, 0.0535]
  - [1.0, 0.0787]
# base (its box, centred on the pan axis), then the link each joint turns: masses from the URDF's inertials
links:
- {name: base, mass: 0.147, size: [0.111, 0.11, 0.0624]}
- {name: shoulder, mass: 0.100006, width: 0.045}
- {name: upper_arm, mass: 0.103, width: 0.035}
- {name: lower_arm, mass: 0.104, width: 0.035}
- {name: wrist, mass: 0.079, width: 0.03}
- {name: gripper, mass: 0.099}
# rad, seed signs. sleep: LeRobot's rest pose (folded back on the base); park: leaning back with the gripper
# high behind the base, out of the overhead camera's view of the board; upright: upper arm and forearm
# vertical, so turning the pan sweeps nothing
named_poses:
  home: [0.0, 0.0, 0.0, 0.0, 0.0]
  sleep: [0.0, -1.70, -1.55, 0.40, 0.0]
  park: [0.0, -1.00, 0.30, 0.60, 0.0]
  upright: [0.0, 0.0, 1.5, 0.0, 0.0]
# the servos (docs/servo-vendors.md): six Feetech STS3215 on one bus, IDs as LeRobot's so101_follower wires
# them. sign = model angle / LeRobot-calibrated angle (the URDF angle, zero at mid-range). A LeRobot
# calibration file, when given, sets each joint's middle tick (armbt.drivers.lerobot_calibration); without
# one the middle is tick 2048. The gripper's ticks: the URDF jaw angle at 4095 / 2 pi ticks a radian from
# 2048 (closed: the jaws touching, -0.17 rad; open: 60 mm, about 0.75 rad), read as linear in between
servos:
  vendor: feetech
  baudrate: 1000000
  joints:
    shoulder_pan:  {id: 1, model: STS3215, sign: -1, drive_mode: 0}
    shoulder_lift: {id: 2, model: STS3215, sign: 1, drive_mode: 0}
    elbow_flex:    {id: 3, model: STS3215, sign: -1, drive_mode: 0}
    wrist_flex:    {id: 4, model: STS3215, sign: -1, drive_mode: 0}
    wrist_roll:    {id: 5, model: STS3215, sign: -1, drive_mode: 0}
  gripper:
    id: 6
    model: STS3215
    mode: position            # a goal at the stroke's end under a torque limit: the jaw stops on the block
    closed_ticks: 1934
    open_ticks: 2537
    min_opening: 0.0
    max_opening: 0.060
    effort: 0.5               # Torque_Limit while grasping, share of stall torque (LeRobot caps the gripper at 50 %)
    holding_margin: 0.0015
    timeout: 2.0
  bus:
    retries: 3
    retry_window: 0.3
    stream_rate: 100
    lookahead: 0.1
# The desk (armbt.world.Board): the SO-101 reaches down vertically from 60 to 260 mm out and only below
# 85 mm (its wrist pitch axis rides 159 mm above a vertical gripper point, its elbow at most 233 mm up), so
# its board is 560 x 415 mm with the tags and event areas inside that reach (docs/arms.md has the reach table).
# Its pan turns 110 deg either way: behind the base line it reaches only a wedge 20 deg deep, so event 1's rows
# start 35 mm behind the line
board:
  x: [-0.28, 0.28]
  y: [-0.135, 0.28]
  tags: {1: [-0.16, 0.01], 2: [0.16, 0.01], 3: [0.16, 0.23], 4: [-0.16, 0.23]}
  tag_size: 0.025
  # the base's footprint (the published base mesh spans x +-55.5 mm, y -66..+26 mm about the pan axis)
  base_box: [-0.0555, 0.0555, -0.055, 0.055]
  # the folded arm's gripper in the sleep pose stays 150 mm up or more: it touches nothing on the board (the box
  # lies within the base's footprint)
  start_box: [-0.01, 0.01, -0.01, 0.01]
  positive: [-0.22, 0.22, 0.02, 0.26]
  sort_origins: {small: [-0.12, -0.03], large: [0.12, -0.03]}
  # each row starts at its inner end (the pan's limit is nearest there) and packs outward on a 5 mm grid,
  # each slot the gap from the blocks already there (the RX200's grid is 25 mm)
  slot_pitch: 0.005
# what the recipes do differently on this arm: a vertical approach only 30 mm above the grasp (no higher
# one is in reach), low hops, the over-the-base waypoint within reach, and places tilted 15 or 30 deg from
# vertical where neither a vertical nor a level one reaches (the second and third block of a stack: rad)
recipe:
  place_psis: [-1.5707963267948966, 0.0, -1.3089969389957472, -1.0471975511965976]
  approach_offset: 0.03
  min_approach_offset: 0.015
  hover_height: 0.20
  transit_heights: [0.07, 0.09, 0.11, 0.14, 0.17, 0.20]
  over_base_radius: 0.10
  over_base_height: 0.20
  finger_open_half: 0.030
  # the gripper's body behind its jaws (the moving jaw's servo and the wrist-roll follower): x -38..+27 mm along
  # the closing axis, 45 mm back from the fingertips to the wrist roll (98 mm), 56 mm across; the twin builds
  # it as this box and the clearance model samples it (56 mm across: wider than the bar model alone)
  gripper_body: [-0.038, 0.027, 0.045, 0.098, 0.028]
  # no bar across the jaws (the Interbotix gripper's, 90 mm wide): its points stay within the body's x span
  gripper_half_width: 0.015
  # a place tilted 15 or 30 deg (a far tag's stack) lands 3-9 mm out along the approach: each layer is drawn back
  # towards its stack's spot by up to 10 mm, or the offsets add up and a 3-high top stands 15+ mm off its tag
  recentre: 0.010
# the usual SO-101 camera: a USB webcam (colour only) 700 mm over the board, 1280 x 720
camera:
  depth: false
  width: 1280
  height: 720
  fy_at_720: 900.0
  eye: [0.0, 0.08, 0.70]
  target: [0.0, 0.08, 0.0]
