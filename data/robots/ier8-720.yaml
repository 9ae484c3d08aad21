# ESTUN iER8-720-MI: 6-axis robot, 8 kg payload, 720 mm reach. Stand-in for the paper's ESTUN
# ER4 welding robot, for which no public kinematic data exist.
#
# Sources:
# - Kinematics, joint ranges, joint speeds and joint accelerations: ESTUN iER8-720-MI data
#   sheet (dimension drawing and specification table), put into the OPW form of
#   M. Brandstoetter, A. Angerer, M. Hofbaur, "An analytical solution of the inverse kinematics
#   problem of industrial serial manipulators with an ortho-parallel basis and a spherical
#   wrist", Austrian Robotics Workshop 2014.
#   Check: at q = 0 the flange is at (a1 + c3 + c4, 0, c1 + c2 - a2) = (0.465, 0, 0.771) m.
# Units: metres, and degrees where the key ends in _deg.
format: coweld-robot/1
name: ier8-720
description: ESTUN iER8-720-MI (8 kg, 720 mm), welding robot (stand-in for the paper's ER4)

opw:
  a1: 0.040     # J1 axis -> J2 axis, horizontal
  a2: -0.040    # forearm offset at the elbow
  b: 0.0
  c1: 0.391     # base plate -> J2 axis
  c2: 0.340     # upper arm
  c3: 0.345     # forearm, J3 axis -> wrist centre
  c4: 0.080     # wrist centre -> flange
  offsets_deg: [0, 0, -90, 0, 0, 0]          # q3 = 0: forearm horizontal
  sign_corrections: [-1, 1, 1, -1, 1, -1]

joints:
  lower_deg: [-170, -80, -190, -190, -120, -360]   # data sheet motion range
  upper_deg: [170, 135, 65, 190, 120, 360]
  max_velocity_deg_s: [335, 330, 405, 500, 450, 705]          # data sheet
  max_acceleration_deg_s2: [1740, 870, 1350, 2200, 2937, 2400]  # data sheet

flange: {position: [0, 0, 0], rpy_deg: [0, 0, 0]}
tool: {position: [0, 0, 0], rpy_deg: [0, 0, 0]}

# Rough collision capsules in the link frames of common/model/robot_model.hpp (see er16-1600.yaml),
# sized from the data-sheet outline with a few centimetres of margin.
capsules:
  - {link: 0, p0: [0, 0, 0.11], p1: [0, 0, 0.16], radius: 0.11}         # base housing (stays above z = 0)
  - {link: 1, p0: [0, 0, 0.12], p1: [0.04, 0, 0.391], radius: 0.10}     # rotating column
  - {link: 1, p0: [0.04, -0.10, 0.391], p1: [0.04, 0.10, 0.391], radius: 0.08}  # J2 shoulder housing
  - {link: 2, p0: [0, 0, 0], p1: [0, 0, 0.34], radius: 0.07}            # upper arm
  - {link: 3, p0: [0, 0, 0], p1: [-0.04, 0, -0.04], radius: 0.08}       # elbow, J3 motor
  - {link: 3, p0: [-0.04, 0, 0], p1: [-0.04, 0, 0.27], radius: 0.055}   # forearm
  - {link: 4, p0: [0, 0, -0.08], p1: [0, 0, 0], radius: 0.05}           # J4 wrist housing
  - {link: 5, p0: [0, -0.05, 0], p1: [0, 0.05, 0], radius: 0.045}       # J5 housing
  - {link: 5, p0: [0, 0, 0], p1: [0, 0, 0.08], radius: 0.04}            # J6 and flange
