# Beyond the paper: a three-link arm (12, 10, 8 cm) on a 25 cm rover. With
# n = 3 links, q has 6 entries and J needs r = 3 extra tasks to be square:
# the rover heading and the elbow angles at joints 2 and 3.
robot:
  rover_length: 0.25
  link_lengths: [0.12, 0.10, 0.08]
initial_configuration: [0.0, 0.0, 0.0, -1.0, 1.4, 0.8]
extra_tasks: [!RoverHeading {}, !ElbowAngle {joint: 2}, !ElbowAngle {joint: 3}]
motion:
  duration: 2.0
  end_effector_target: [0.5, 0.3]
  extra_task_target: [0.6, 1.5707963268, 1.9]
weights:
  rover_rates: [0.0, 0.0, 0.0]
  arm_rates: [0.0, 0.0, 0.0]
  nonholonomic: 1.0
  end_effector: [1.0, 1.0]
  extra_tasks: [1.0, 1.0, 1.0]
feedback_gains: [0.0, 1.0, 1.0, 1.0, 1.0, 1.0]
simulator_config:
  integration_scheme: runge_kutta3
  max_step_size: 0.01
  accuracy: 1.0e-6
  use_error_control: true
simulation_duration: 4.0
log_period: 0.01
