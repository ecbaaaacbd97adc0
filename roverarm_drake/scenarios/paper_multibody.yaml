# The paper's motion (section 3 of Seraji's "Motion control of rover-mounted
# manipulators"), for the physical rover of `--plant multibody`: the same
# 20 cm rover, two 10 cm links, start and targets as paper.yaml. A physical
# rover cannot jump to full speed at t = 0, so the straight lines run with a
# quintic time scaling (zero rate and acceleration at both ends) over 2 s
# instead of 1 s at constant rate; the drift correction K is 5/s instead of
# 0.1/s, to take up what wheels, contact and servo loops add. The controller
# is sampled at 100 Hz (the plant steps at 1 kHz) and the run logged at 50 Hz.
# It also runs with the kinematic plant (--plant kinematic).
plant: multibody                 # the CLI's plant unless --plant says otherwise
robot:
  rover_length: 0.20            # l, rear-axle midpoint R to front-axle midpoint P (m)
  link_lengths: [0.10, 0.10]    # l_1, l_2 (m)
# q = [x_f, y_f, phi, theta_1, theta_2] = (30 cm, 15 cm, 0, -75 deg, 150 deg)
initial_configuration: [0.30, 0.15, 0.0, -1.3089969390, 2.6179938780]
extra_tasks: [!RoverHeading {}, !ElbowAngle {joint: 2}]
motion:                          # straight lines in task space, then hold
  duration: 2.0                  # tau (s)
  time_scaling: quintic          # 10 s^3 - 15 s^4 + 6 s^5: no step of speed at t = 0 or tau
  end_effector_target: [0.6518, 0.45]
  extra_task_target: [0.5235987756, 1.5707963268]   # phi 30 deg, psi 90 deg
weights:
  rover_rates: [0.0, 0.0, 0.0]   # W_a diagonal (xdot_f, ydot_f, phidot)
  arm_rates: [0.0, 0.0]          # W_b diagonal
  nonholonomic: 1.0              # W_r
  end_effector: [1.0, 1.0]       # W_e
  extra_tasks: [1.0, 1.0]        # W_c
feedback_gains: [0.0, 5.0, 5.0, 5.0, 5.0]   # K diagonal (1/s), row order of J
simulator_config:                # used by the kinematic plant; the multibody plant steps at multibody.time_step
  integration_scheme: runge_kutta3
  max_step_size: 0.01
  accuracy: 1.0e-6
  use_error_control: true
controller:
  sample_period: 0.01            # s: the multibody block samples the command at 100 Hz
simulation_duration: 3.0         # tau + 1 s
log_period: 0.02
multibody:                       # every key optional; these are the defaults
  time_step: 0.001               # s, MultibodyPlant discrete step
  discrete_contact_approximation: sap   # sap | lagged | similar (tamsi ignores PD gains)
  contact_model: point
  friction: 1.0                  # Coulomb, wheels and ground
  chassis_mass: 1.0              # kg, with the arm's turret
  wheel_mass: 0.05               # kg, each
  steering_knuckle_mass: 0.01    # kg, each
  arm_link_mass: 0.05            # kg, each
  wheel_radius: 0.03             # m
  wheel_width: 0.02              # m
  track_width: 0.14              # m, between left and right wheel centres
  arm_height: 0.09               # m, the arm's plane above the ground
  steering_gains: {p: 5.0, d: 0.1}   # N m/rad, N m s/rad
  drive_gains: {p: 0.0, d: 1.0}      # p = 0: a wheel-speed loop
  arm_gains: {p: 5.0, d: 0.2}
  tip_over_angle: 0.7853981634   # rad, the run stops past 45 deg of roll or pitch
