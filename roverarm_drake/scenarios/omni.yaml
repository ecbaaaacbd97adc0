# The paper's simulation (section 3) on a holonomic base: the same arm, start and targets
# (tip on a straight line from (35.18, 15) cm to (65.18, 45) cm in 1 s, heading to 30 deg,
# elbow to 90 deg). The base moves sideways as freely as forwards, so there is no no-slip row
# and J has one row fewer than q has coordinates; the scenario adds the one more task the
# paper's introduction calls for when the base is "extra joints": P's y coordinate, from 15 cm
# to 40 cm, so that J is square and W_v = 0 as in the paper.
robot:
  drive: !Omnidirectional {}
  link_lengths: [0.10, 0.10]    # l_1, l_2 (m)
# q = [x_P, y_P, phi, theta_1, theta_2] = (30 cm, 15 cm, 0, -75 deg, 150 deg)
initial_configuration: [0.30, 0.15, 0.0, -1.3089969390, 2.6179938780]
extra_tasks: [!RoverHeading {}, !ElbowAngle {joint: 2}, !RoverPosition {axis: y}]
motion:
  duration: 1.0
  end_effector_target: [0.6518, 0.45]
  extra_task_target: [0.5235987756, 1.5707963268, 0.40]   # phi 30 deg, psi 90 deg, y_P 40 cm
weights:
  rover_rates: [0.0, 0.0, 0.0]
  arm_rates: [0.0, 0.0]
  end_effector: [1.0, 1.0]
  extra_tasks: [1.0, 1.0, 1.0]
feedback_gains: [0.1, 0.1, 0.0, 0.0, 0.0]   # K diagonal, row order of J: x_e, y_e, phi, psi, y_P
simulator_config:
  integration_scheme: runge_kutta3
  max_step_size: 0.01
  accuracy: 1.0e-6
  use_error_control: true
simulation_duration: 3.0
log_period: 0.01
