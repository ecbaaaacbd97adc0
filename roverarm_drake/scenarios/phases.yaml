# On-line task changes in one run (paper, section 4: "the ability to change the
# task specifications and the task weighting factors on-line"). Phase 0: the
# paper's motion with the rover heading and the elbow angle as extra tasks.
# From t = 2 s the heading is freed: the elbow is held at 90 deg and the
# shoulder joint points the upper arm straight ahead while the end effector
# moves on. From t = 4.5 s the heading is a task again: turn the rover back to 17 deg.
robot:
  rover_length: 0.20
  link_lengths: [0.10, 0.10]
initial_configuration: [0.30, 0.15, 0.0, -1.3089969390, 2.6179938780]
extra_tasks: [!RoverHeading {}, !ElbowAngle {joint: 2}]
motion:
  duration: 1.0
  end_effector_target: [0.6518, 0.45]
  extra_task_target: [0.5235987756, 1.5707963268]
weights:
  rover_rates: [0.0, 0.0, 0.0]
  arm_rates: [0.0, 0.0]
  nonholonomic: 1.0
  end_effector: [1.0, 1.0]
  extra_tasks: [1.0, 1.0]
feedback_gains: [0.0, 2.0, 2.0, 2.0, 2.0]
phases:
  - start_time: 2.0             # free the heading; hold the elbow, point the upper arm ahead
    extra_tasks: [!ElbowAngle {joint: 2}, !JointAngle {joint: 1}]
    motion:
      duration: 1.5
      end_effector_target: [0.80, 0.55]
      extra_task_target: [1.5707963268, 0.0]
    weights:
      rover_rates: [0.0, 0.0, 0.0]
      arm_rates: [0.0, 0.0]
      nonholonomic: 1.0
      end_effector: [1.0, 1.0]
      extra_tasks: [1.0, 1.0]
    feedback_gains: [0.0, 2.0, 2.0, 2.0, 2.0]
  - start_time: 4.5             # the heading is a task again (0.3 rad), the elbow stays at 90 deg
    extra_tasks: [!RoverHeading {}, !ElbowAngle {joint: 2}]
    motion:
      duration: 1.5
      end_effector_target: [1.00, 0.55]
      extra_task_target: [0.3, 1.5707963268]
    weights:
      rover_rates: [0.0, 0.0, 0.0]
      arm_rates: [0.0, 0.0]
      nonholonomic: 1.0
      end_effector: [1.0, 1.0]
      extra_tasks: [1.0, 1.0]
    feedback_gains: [0.0, 2.0, 2.0, 2.0, 2.0]
simulator_config:
  integration_scheme: runge_kutta3
  max_step_size: 0.01
  accuracy: 1.0e-6
  use_error_control: true
simulation_duration: 7.0
log_period: 0.01
