# The simulation of section 3 of Seraji's "Motion control of rover-mounted
# manipulators" (docs/paper.md item 9), in SI units: a 20 cm rover with a
# two-link arm (10 cm links), rover heading and elbow angle as extra tasks.
robot:
  rover_length: 0.20            # l, rear-axle midpoint R to front-axle midpoint P (m)
  link_lengths: [0.10, 0.10]    # l_1, l_2 (m)
# q = [x_f, y_f, phi, theta_1, theta_2] = (30 cm, 15 cm, 0, -75 deg, 150 deg)
initial_configuration: [0.30, 0.15, 0.0, -1.3089969390, 2.6179938780]
extra_tasks: [!RoverHeading {}, !ElbowAngle {joint: 2}]
motion:                          # eq. 30: straight lines in task space, then hold
  duration: 1.0                  # tau (s)
  end_effector_target: [0.6518, 0.45]
  extra_task_target: [0.5235987756, 1.5707963268]   # phi 30 deg, psi 90 deg
weights:
  rover_rates: [0.0, 0.0, 0.0]   # W_a diagonal (xdot_f, ydot_f, phidot)
  arm_rates: [0.0, 0.0]          # W_b diagonal
  nonholonomic: 1.0              # W_r
  end_effector: [1.0, 1.0]       # W_e
  extra_tasks: [1.0, 1.0]        # W_c
feedback_gains: [0.0, 0.1, 0.1, 0.0, 0.0]   # K diagonal, row order of J
simulator_config:                # pydrake SimulatorConfig, as is
  integration_scheme: runge_kutta3
  max_step_size: 0.01
  accuracy: 1.0e-6
  use_error_control: true
simulation_duration: 3.0
log_period: 0.01
