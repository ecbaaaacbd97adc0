# diff_drive.yaml's differential-drive base, arm, start and targets, for the physical rover
# of `--plant multibody`: two driven wheels on one axle (their speed loops track
# (v -/+ omega w / 2) / rho), a ball caster ahead of the axle, the arm over the axle
# midpoint (axle_offset d = 0). The motion settings are paper_multibody.yaml's: the
# straight lines run with a quintic time scaling over 2 s, the drift correction K is 5/s,
# the controller is sampled at 100 Hz (the plant steps at 1 kHz), the run logged at 50 Hz.
# It also runs with the kinematic plant (--plant kinematic).
plant: multibody                 # the CLI's plant unless --plant says otherwise
robot:
  drive: !DifferentialDrive {axle_offset: 0.0, track_width: 0.3, wheel_radius: 0.05}
  link_lengths: [0.10, 0.10]    # l_1, l_2 (m)
# q = [x_f, y_f, phi, theta_1, theta_2] = (30 cm, 15 cm, 0, -75 deg, 30 deg), as diff_drive.yaml
initial_configuration: [0.30, 0.15, 0.0, -1.3089969390, 0.5235987756]
extra_tasks: [!RoverHeading {}, !ElbowAngle {joint: 2}]
motion:
  duration: 2.0                  # tau (s)
  time_scaling: quintic          # no step of speed at t = 0 or tau
  end_effector_target: [0.6518, 0.45]
  extra_task_target: [0.5235987756, 1.5707963268]   # phi 30 deg, psi 90 deg
weights:
  rover_rates: [0.0, 0.0, 0.0]
  arm_rates: [0.0, 0.0]
  nonholonomic: 1.0
  end_effector: [1.0, 1.0]
  extra_tasks: [1.0, 1.0]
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
multibody:                       # wheel radius and track width are robot.drive's
  time_step: 0.001               # s
  friction: 1.0                  # Coulomb, wheels and ground
  chassis_mass: 1.0              # kg, with the arm's turret and the caster
  wheel_mass: 0.05               # kg, each
  arm_link_mass: 0.05            # kg, each
  wheel_width: 0.02              # m
  arm_height: 0.12               # m, the arm's plane above the ground (clears the 0.1 m wheel tops)
  caster_radius: 0.01            # m, a ball caster under the chassis
  caster_offset: 0.12            # m, from the axle forward to the caster
  caster_friction: 0.01          # Coulomb, the caster's ball
  drive_gains: {p: 0.0, d: 1.0}  # p = 0: a wheel-speed loop
  arm_gains: {p: 5.0, d: 0.2}
