# Task library: manipulability by gradient projection (paper, section 3: a
# kinematic function can be "projection of the gradient of an objective
# function"). The second extra task is w = sqrt(det(J_a J_a^T)) of the arm,
# driven toward its maximum l1 l2 = 0.01 m^2 (elbow at 90 deg) while the tip
# follows the paper's straight line and the heading turns to 30 deg. The row
# grad w vanishes at the maximum, so the rover rates carry a small damping.
robot:
  rover_length: 0.20
  link_lengths: [0.10, 0.10]
initial_configuration: [0.30, 0.15, 0.0, -1.3089969390, 2.6179938780]
extra_tasks: [!RoverHeading {}, !Manipulability {}]
motion:
  duration: 1.0
  end_effector_target: [0.6518, 0.45]
  extra_task_target: [0.5235987756, 0.01]
weights:
  rover_rates: [1.0e-4, 1.0e-4, 1.0e-4]
  arm_rates: [0.0, 0.0]
  nonholonomic: 1.0
  end_effector: [1.0, 1.0]
  extra_tasks: [1.0, 1.0]
feedback_gains: [0.0, 5.0, 5.0, 5.0, 5.0]
simulator_config:
  integration_scheme: runge_kutta3
  max_step_size: 0.01
  accuracy: 1.0e-6
  use_error_control: true
simulation_duration: 5.0
log_period: 0.01
