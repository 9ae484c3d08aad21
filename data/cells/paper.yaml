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
format: coweld-cell/1
name: paper
description: >-
  Gan et al. 2019 pipe-on-pipe saddle weld: robot1 and robot2 (ER16-1600) hold pipes a and b,
  robot3 (iER8-720-MI standing in for the ER4) carries the torch. Layout reconstructed.

# The world frame is the base of this robot; its base pose must therefore be the identity.
world_frame: robot1

robots:
  # Transfer robot 1: at the world origin, facing +x (towards the object's search box).
  - name: robot1
    model: er16-1600              # data/robots/er16-1600.yaml
    role: transfer
    base: {position: [0.0, 0.0, 0.0], rpy_deg: [0, 0, 0]}
    # Ready pose: forearm horizontal, flange pointing down; well inside every joint range.
    home_deg: [0, 0, 0, 0, 90, 0]
    # Gripper: 0.15 m from the flange along its z axis (ASSUMED), TCP between the jaws.
    tool: {position: [0.0, 0.0, 0.15], rpy_deg: [0, 0, 0]}
    # Robot1 grips the free end face of Ra on the -x side (grasp end "-" below).
    # Quote "+" and "-": a bare - starts a YAML list.
    grasp: {pipe: a, end: "-", roll_deg: 0}

  # Transfer robot 2: 1.5 m from robot1 along -y, same orientation, so the object's search box
  # (y -1.0 .. -0.5) lies between the two.
  - name: robot2
    model: er16-1600
    role: transfer
    base: {position: [0.0, -1.5, 0.0], rpy_deg: [0, 0, 0]}
    home_deg: [0, 0, 0, 0, 90, 0]
    tool: {position: [0.0, 0.0, 0.15], rpy_deg: [0, 0, 0]}
    # Rb's only free end is its top face (its other end is the joint with Ra).
    grasp: {pipe: b, end: "+", roll_deg: 0}

  # Welding robot: on a 0.30 m pedestal (see obstacles) half-way between the transfer robots and
  # 0.95 m out along x, turned 180 deg about z so that it faces the object from the +x side.
  - name: robot3
    model: ier8-720               # data/robots/ier8-720.yaml
    role: welding
    base: {position: [0.95, -0.75, 0.30], rpy_deg: [0, 0, 180]}
    home_deg: [0, 0, 0, 0, 90, 0]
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
  # min-rotation: the object only tilts (no spin about the vertical), the torch turns about its
  # own axis to follow the seam. The paper's yaw = theta (fixed-travel) turns the object once
  # about the vertical per revolution, so both grippers would have to orbit the object: with
  # this reconstructed layout that is feasible at 8 of 216 positions of a 6x6x6 lattice over
  # the search box (robot1 runs out of J5 range; measured with the placement objective), and
  # the dense trajectory fails even there. min-rotation: 46 of 216, and the GA finds a plan.
  orientation: min-rotation
  position_mode: origin-fixed    # the paper's Eq. 5 (x = y = z = 0 in the object trajectory)
  time_law: constant-travel-speed  # the code's default; the paper's law is uniform-theta
  max_travel_acceleration_mm_s2: 20   # smooth start and stop (ASSUMED; reaches 5 mm/s in 0.25 s)
  max_travel_jerk_mm_s3: 200
  segments_deg: [[0, 360]]       # one full turn; split into segments if a full turn collides
  # World triad for the seam frame: the tangent runs along +y_w, b x t along -x_w (away from
  # robot3), the bisector up. e_travel x e_side must be +z_w.
  e_travel: [0, 1, 0]
  e_side: [-1, 0, 0]

planner:
  ga:                            # ASSUMED GA settings; the paper plots ~50 generations (Fig. 8)
    population: 40
    generations: 60
    crossover: 0.8
    mutation: 0.1
    seed: 1
  # Box for the initial position p of frame o in w (paper Section 3.2): it contains the paper's
  # optimum [0.5, -0.75, 0.404] m, between the two transfer robots and in front of robot3.
  search_box:
    min: [0.3, -1.0, 0.2]
    max: [0.8, -0.5, 0.7]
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
  min: [-0.6, -2.2, -0.05]
  max: [1.8, 0.7, 2.0]

obstacles:
  # Robot3's pedestal: 0.30 m high, its top face at the robot's base. A collision check should
  # not test robot3's link 0 against it.
  - {name: pedestal, shape: box, position: [0.95, -0.75, 0.15], rpy_deg: [0, 0, 0], size: [0.40, 0.40, 0.30]}
