# The cell of Gan, Duan, Chen, Dai, "Multi-Robot Trajectory Planning and Position/Force
# Coordination Control in Complex Welding Tasks" (2019): two ESTUN ER16 transfer robots hold
# the two pipes, a welding robot (the paper's ER4; here the iER8-720-MI stand-in) welds the
# saddle seam between them.
#
# The paper gives the workpiece, the controller gains and the optimal initial position it found
# ([0.5, -0.75, 0.404] m) but no base poses: the layout below is our reconstruction, not the
# paper's. Values marked ASSUMED are our choices where the paper is silent.
#
# Units: SI (m, rad, s, N, kg) unless the key says otherwise (_deg: degrees, _mm_s: mm/s, ...).
# Frames: world w = base of robot1 (the paper's convention, see world_frame); object frame o at
# the intersection of the pipe centre lines, x along pipe a (Ra), z along pipe b (Rb).
#
# paper-clear: the same cell (workpiece, robot models, process speeds and angles, control, sim)
# in a layout whose whole job passes the collision check (coweld plan without --no-check).
# paper.yaml's layout cannot: with min-rotation pipe b's top, and with it robot2's gripper and
# arm, circles the torch once per turn, so robot2's arm sweeps a closed surface around the torch
# and robot3's arm must cross it somewhere, wherever the robots stand. Here the object turns
# about pipe b (fixed-travel, the paper's yaw = theta): pipe b and robot2 only nod, the torch
# stays put, and only robot1 follows pipe a round, reaching it from below so that its arm never
# passes over the torch. The changes from paper.yaml, each explained where it is made:
# robot bases and homes, robot1's angled gripper, robot2's riser, robot3 hung from a gantry,
# orientation and seam triad, search box, bounds.
format: coweld-cell/1
name: paper-clear
description: >-
  Gan et al. 2019 pipe-on-pipe saddle weld, collision-free layout: robot1 and robot2 (ER16-1600)
  hold pipes a and b, robot3 (iER8-720-MI standing in for the ER4), hung from a gantry, carries
  the torch. The object turns about pipe b (fixed-travel).

# The world frame is the base of this robot; its base pose must therefore be the identity.
world_frame: robot1

robots:
  # Transfer robot 1: at the world origin on the floor, facing +x. The object is 1.1-1.2 m out
  # and as high above robot1's base: pipe a's end circles pipe b's axis in a plane tilted 45-75
  # deg (falling away from robot1), and robot1 reaches it from below with its upper arm forward
  # and the forearm rising to the wrist (the elbow stays 0.3-0.7 m above the floor), so its arm
  # stays on the far side of that plane from the torch and robot2.
  - name: robot1
    model: er16-1600              # data/robots/er16-1600.yaml
    role: transfer
    base: {position: [0.0, 0.0, 0.0], rpy_deg: [0, 0, 0]}
    # Ready pose: folded below and beyond the object (wrist at about (1.41, 0, 0.78) m, 0.5 m
    # from the object), on the same IK branch as the weld: the tracker starts from the branch
    # nearest the home pose, and the usual elbow-up branch bends J5 up to 128 deg here.
    home_deg: [0, 100, -130, 0, -64, 0]
    # Gripper: 0.15 m from the flange to the TCP between the jaws (ASSUMED), on a 30 deg
    # angled adapter: the jaws' axis is turned 30 deg about the flange y axis. With a straight
    # gripper the forearm and the pipe axis are more than 111 deg apart for part of every turn
    # wherever robot1 stands (the pipe axis sweeps a full circle, the forearm cannot follow it),
    # and from about 104 deg on the flange end of the gripper meets the forearm (capsule model).
    # The adapter keeps J5 within 64-87 deg over the turn.
    tool: {position: [-0.075, 0.0, 0.1299], rpy_deg: [0, -30, 0]}
    # Robot1 grips the free end face of Ra on the -x side (grasp end "-" below).
    # Quote "+" and "-": a bare - starts a YAML list.
    grasp: {pipe: a, end: "-", roll_deg: 0}

  # Transfer robot 2: on a 0.85 m riser (see obstacles) on the +y side of pipe b's top, facing
  # -y. Pipe b leans 45-75 deg towards +x and only nods (fixed-travel), so robot2's wrist stays
  # within 0.2 m of (1.45, 0, 1.4) m; reaching it from the side keeps J5 at 45-90 deg (from
  # +x, behind the pipe, the forearm lines up with the gripper: J5 near 0 and a J4 speed limit
  # at some of the GA's positions).
  - name: robot2
    model: er16-1600
    role: transfer
    base: {position: [1.45, 0.9, 0.9], rpy_deg: [0, 0, 270]}
    # Ready pose: upper arm back, wrist 0.4 m behind the weld pose, clear of the other robots.
    home_deg: [0, -55, 40, 0, 60, 0]
    tool: {position: [0.0, 0.0, 0.15], rpy_deg: [0, 0, 0]}
    # Rb's only free end is its top face (its other end is the joint with Ra).
    grasp: {pipe: b, end: "+", roll_deg: 0}

  # Welding robot: hung upside down from a gantry beam (see obstacles), 0.5 m on robot1's side
  # of the object and 1.2 m above it: the torch comes from above, over the region robot1's
  # arm never enters, and away from robot2.
  - name: robot3
    model: ier8-720               # data/robots/ier8-720.yaml
    role: welding
    base: {position: [0.65, 0.0, 2.4], rpy_deg: [180, 0, 0]}
    # Ready pose: J1 turned 90 deg, the arm parked sideways (wrist 0.45 m off the object's
    # vertical), so the approach and the retreat swing the torch in from the side, above.
    home_deg: [90, 122, -173, 0, -40, 0]
    # Torch: ASSUMED straight torch, TCP at the contact tip 0.30 m along the flange z axis.
    # (The process standoff below adds the contact-tip-to-work distance.)
    tool: {position: [0.0, 0.0, 0.30], rpy_deg: [0, 0, 0]}

# The two pipes of the paper's Section 5.1. Radii are outer radii; Rb stands on Ra. See
# common/model/workpiece.hpp for the geometry and the simplification behind the mass properties.
workpiece:
  pipe_a: {radius: 0.051, length: 0.12}    # Ra, the lower pipe
  pipe_b: {radius: 0.0445, length: 0.08}   # Rb, the upper pipe
  wall: 0.003                              # h = 3 mm
  density: 1000                            # kg/m^3 (paper; light, as in its simulation)

process:
  # ASSUMED 5 mm/s: a typical travel speed for a 3 mm wall fillet; the paper gives none.
  travel_speed_mm_s: 5
  # Torch along the fillet bisector (ship-type position), pushing 10 deg into the travel
  # direction (ASSUMED, common practice).
  work_angle_deg: 0
  travel_angle_deg: 10
  standoff: 0.015                # 15 mm contact tip to work distance (ASSUMED)
  # fixed-travel (the paper's yaw = theta): the seam frame stays fixed in the world, so the
  # object turns once about pipe b per revolution, pipe b only nods (45-75 deg from vertical)
  # and robot2 only spins its J6; robot1 follows pipe a's end round. min-rotation (paper.yaml)
  # makes pipe b's top circle the torch instead: robot2's arm then has to cross robot3's.
  orientation: fixed-travel
  position_mode: origin-fixed    # the paper's Eq. 5 (x = y = z = 0 in the object trajectory)
  time_law: constant-travel-speed  # the code's default; the paper's law is uniform-theta
  max_travel_acceleration_mm_s2: 20   # smooth start and stop (ASSUMED; reaches 5 mm/s in 0.25 s)
  max_travel_jerk_mm_s3: 200
  segments_deg: [[0, 360]]       # one full turn; split into segments if a full turn collides
  # World triad for the seam frame: the tangent runs along -y_w, b x t along +x_w, the bisector
  # up; pipe b leans towards +x_w, away from robot1 and robot3. e_travel x e_side must be +z_w.
  e_travel: [0, -1, 0]
  e_side: [1, 0, 0]

planner:
  ga:                            # ASSUMED GA settings; the paper plots ~50 generations (Fig. 8)
    population: 40
    generations: 60
    crossover: 0.8
    mutation: 0.1
    seed: 1
  # Box for the initial position p of frame o in w (paper Section 3.2): +-0.1 m around the position
  # the layout was designed for, (1.15, 0, 1.2) m. (The paper's optimum [0.5, -0.75, 0.404] m
  # belongs to its own, unpublished, layout.)
  search_box:
    min: [1.05, -0.1, 1.1]
    max: [1.25, 0.1, 1.3]
  weights: {k_dm: 0.5, k_fm: 0.3, k_gje: 0.2}   # paper Eq. 2
  # FM: a x b grid of torch rotations about y (alpha) and z (beta). The paper gives no ranges:
  # ASSUMED +-20 deg of tilt and +-90 deg of turn about the torch axis.
  fm_grid:
    alpha_deg: [-20, 20]
    alpha_count: 5
    beta_deg: [-90, 90]
    beta_count: 7
  datbdmm_aggregate: min         # the weakest point of the trajectory decides
  evaluation_samples: 36         # seam samples per objective evaluation (every 10 deg)
  gje_weights: [1.0, 1.0, 1.0, 0.3, 0.3, 0.3]   # big axes move more mass (ASSUMED)
  singularity_margin_deg: 5
  controller_period: 0.005       # 5 ms, the paper's cycle (Section 5.2)

# Symmetric adaptive variable impedance (paper Section 4; common/control/impedance.hpp), the
# paper's gains.
# Rotational axes have M = B = 0: not compliant.
control:
  controller: adaptive           # adaptive | constant (sigma = 0) | none (position control)
  M:   [1, 1, 1, 0, 0, 0]
  B:   [65, 65, 65, 0, 0, 0]
  M_I: [1, 1, 1, 0, 0, 0]
  B_I: [90, 90, 90, 0, 0, 0]
  sigma: 0.01                    # per sampling period lambda (the inner loops)
  # The outer loop, changed from the paper (whose outer law has sigma and no stiffness): the
  # object hangs free between the grasps, so moving it does not change the external force the
  # robots measure. A damper-only outer loop integrates every external force error (the
  # disturbance, sensor noise, small model errors) into a drift; measured here, 30 mm within
  # 60 s up to the correction limit, 36 mm with adaptation, which integrates it twice. A spring
  # back to the plan with no adaptation bounds the yield to force / K: 7.9 mm max for the 7 N
  # disturbance with K = 2000 N/m (see common/model/cell_model.hpp, ControlSettings::K).
  sigma_outer: 0
  K: [2000, 2000, 2000, 0, 0, 0]
  lambda: 0.005
  desired_internal_wrench: [0, 0, 15, 0, 0, 0]  # 15 N squeeze along z (paper Section 5.1)
  internal_ramp_time: 1.0        # grasp: ramp from 0 to 15 N in 1 s (ASSUMED)
  # The second reference case (15 N +- 5 N at 0.2 Hz, common/control/internal_force_profile.hpp):
  # set amplitude to [0,0,5,0,0,0].
  internal_wave: {amplitude: [0, 0, 0, 0, 0, 0], frequency: 0.2}
  # Calibration value (not the plant's truth): the grasp stiffness the controller assumes,
  # per TCP axis [kx ky kz] N/m, [krx kry krz] N m/rad. With it the welding robot follows the
  # object's pose estimated from robot1's measured joints and wrist wrench (robot1's base is the
  # world, so it is trusted; robot2's is not), instead of the corrected pose T_mr: an unknown
  # base error of robot2 and the grasp deflection under the disturbance move the real object
  # 1-2 mm away from T_mr. Set to the simulator's sim.grasp below, as a calibration would find
  # it. Leave it out to follow T_mr (the paper's scheme).
  grasp_stiffness: [5.0e3, 5.0e3, 5.0e3, 50, 50, 50]

# The simulated cell (board/sim/cell_plant.hpp).
sim:
  time_step: 0.001               # 1 kHz plant, the F/T sensors' rate
  # Gripper + sensor + pipe compliance between flange and pipe. 5e3 N/m is the code's default;
  # the rest are ASSUMED (damping near critical for the 0.18 kg workpiece on two grasps).
  grasp:
    stiffness: 5.0e3             # N/m
    rotational_stiffness: 50     # N m/rad
    damping: 50                  # N s/m
    rotational_damping: 0.5      # N m s/rad
  # Optoforce HEX-70-XE-1000N class sensor (paper Section 5.2): 1 kHz over UDP. Noise and bias
  # ASSUMED (a few tenths of a newton).
  ft_sensor:
    rate: 1000
    noise: [0.2, 0.2, 0.2, 0.01, 0.01, 0.01]    # std dev, N and N m
    bias: [0.3, -0.2, 0.4, 0.005, -0.005, 0.0]  # N and N m
  encoder_resolution_deg: 0.000343  # 20-bit per joint revolution (360 / 2^20), ASSUMED
  servo: {bandwidth: 20, damping: 0.9}   # Hz and damping ratio of each joint's servo (ASSUMED)
  # What the controller does not know: robot2's base is off by 2 mm and 0.2 deg (ASSUMED).
  base_errors:
    - {robot: robot2, position: [0.002, 0.0, 0.0], rpy_deg: [0, 0, 0.2]}
  # External force on the object along x and y (paper Fig. 9: a step and a slowly varying
  # part). The figure's values are not in the text: magnitudes ASSUMED, a third of the 15 N
  # internal force.
  disturbance:
    step: {force: [5.0, 5.0, 0.0], time: 3.0}
    wave: {amplitude: [3.0, 3.0, 0.0], frequency: 0.1, start: 5.0}
  seed: 1

# The whole cell box for the collision map (everything outside is out of reach anyway).
bounds:
  min: [-1.0, -2.0, -0.05]
  max: [3.0, 2.0, 3.2]

obstacles:
  # Robot2's riser: 0.85 m high, its top 5 cm below the base (a mounting plate; the link 1
  # capsule reaches 2 cm below the base plane).
  - {name: riser_robot2, shape: box, position: [1.45, 0.9, 0.425], rpy_deg: [0, 0, 270], size: [0.44, 0.44, 0.85]}
  # Robot3's gantry: a beam along y, 3 cm above robot3's (inverted) base, on two legs at
  # y = +-1.6 m, outside every robot's working range.
  - {name: gantry_beam, shape: box, position: [0.65, 0.0, 2.53], rpy_deg: [0, 0, 0], size: [0.34, 3.4, 0.2]}
  - {name: gantry_leg_pos, shape: box, position: [0.65, 1.6, 1.215], rpy_deg: [0, 0, 0], size: [0.2, 0.2, 2.43]}
  - {name: gantry_leg_neg, shape: box, position: [0.65, -1.6, 1.215], rpy_deg: [0, 0, 0], size: [0.2, 0.2, 2.43]}
