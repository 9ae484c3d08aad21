# ESTUN ER16-1600: 6-axis industrial robot, 16 kg payload, 1600 mm reach. In the paper's cell
# (Gan et al. 2019) two of them are the transfer robots that hold the pipes.
#
# Sources:
# - Kinematics and joint ranges: ESTUN ER16-1600 data sheet (dimension drawing and
#   specification table), put into the OPW form of M. Brandstoetter, A. Angerer, M. Hofbaur,
#   "An analytical solution of the inverse kinematics problem of industrial serial manipulators
#   with an ortho-parallel basis and a spherical wrist", Austrian Robotics Workshop 2014.
#   Check: at q = 0 the flange is at (a1 + c3 + c4, 0, c1 + c2 - a2) = (1.005, 0, 1.222) m.
#   An independent modified-DH form of the same arm is in tests/support/test_robots.hpp.
# - Joint speeds: ESTUN publishes no speed figures for the ER16-1600. These are the figures of
#   ESTUN's iER12-1510 data sheet (a robot of the same size class), used as a stand-in.
# - Joint accelerations: no public figure either. ASSUMED conservative values, well below the
#   iER8-720-MI's data-sheet figures (the heavier arm accelerates less); welding motion is
#   slow, so these only bound approach/retreat moves. Replace with measured values when known.
# Units: metres, and degrees where the key ends in _deg.
format: coweld-robot/1
name: er16-1600
description: ESTUN ER16-1600 (16 kg, 1600 mm), transfer robot of the paper's cell

opw:
  a1: 0.160     # J1 axis -> J2 axis, horizontal
  a2: -0.130    # forearm offset at the elbow (negative: the forearm sits above the J3 axis at q = 0)
  b: 0.0        # no lateral offset
  c1: 0.412     # base plate -> J2 axis, vertical
  c2: 0.680     # upper arm, J2 axis -> J3 axis
  c3: 0.750     # forearm, J3 axis -> wrist centre
  c4: 0.095     # wrist centre -> flange
  # OPW angle theta_i = sign_corrections[i] * q_i - offsets[i]: q3 = 0 is the forearm
  # horizontal (ESTUN's zero), which is theta3 = +90 deg in OPW terms.
  offsets_deg: [0, 0, -90, 0, 0, 0]
  sign_corrections: [-1, 1, 1, -1, 1, -1]

joints:
  lower_deg: [-180, -60, -170, -360, -130, -360]   # data sheet motion range
  upper_deg: [180, 140, 80, 360, 130, 360]
  max_velocity_deg_s: [235, 235, 285, 480, 410, 705]           # iER12-1510 figures (see above)
  max_acceleration_deg_s2: [500, 400, 500, 900, 900, 1200]     # assumed (see above)

# OPW flange = mechanical flange (ISO 9409 plate); the cell file sets gripper or torch TCPs.
flange: {position: [0, 0, 0], rpy_deg: [0, 0, 0]}
tool: {position: [0, 0, 0], rpy_deg: [0, 0, 0]}

# Rough collision capsules (segment p0-p1 swept by a sphere of `radius`), in the link frames of
# common/model/robot_model.hpp: 0 base, 1 after J1 (base origin), 2 at the J2 axis (z along the upper
# arm), 3 at the J3 axis (z along the forearm, wrist centre at (a2, 0, c3)), 4 wrist centre
# after J4, 5 wrist centre after J5, 6 OPW flange. Sized from the data-sheet outline with a few
# centimetres of margin: they should cover the arm, not hug it.
capsules:
  - {link: 0, p0: [0, 0, 0.18], p1: [0, 0, 0.25], radius: 0.18}         # base housing (stays above z = 0)
  - {link: 1, p0: [0, 0, 0.15], p1: [0.16, 0, 0.412], radius: 0.17}     # rotating column
  - {link: 1, p0: [0.16, -0.17, 0.412], p1: [0.16, 0.17, 0.412], radius: 0.13}  # J2 shoulder housing
  - {link: 2, p0: [0, 0, 0], p1: [0, 0, 0.68], radius: 0.11}            # upper arm
  - {link: 3, p0: [0, 0, 0], p1: [-0.13, 0, -0.05], radius: 0.14}       # elbow, J3 motor
  - {link: 3, p0: [-0.13, 0, 0], p1: [-0.13, 0, 0.62], radius: 0.09}    # forearm tube
  - {link: 4, p0: [0, 0, -0.14], p1: [0, 0, 0], radius: 0.08}           # J4 wrist housing
  - {link: 5, p0: [0, -0.08, 0], p1: [0, 0.08, 0], radius: 0.07}        # J5 housing
  - {link: 5, p0: [0, 0, 0], p1: [0, 0, 0.095], radius: 0.065}          # J6 and flange
