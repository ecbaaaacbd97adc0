# The paper's rover and arm (docs/paper.md) drive 60 cm ahead past a post that stands on the straight
# line of the end effector's motion: the distance rows of docs/obstacles.md steer the arm and the rover
# around it, then the end effector reaches its target.
robot:
  rover_length: 0.20            # l, R to P (m)
  link_lengths: [0.10, 0.10]    # l_1, l_2 (m)
initial_configuration: [0.30, 0.15, 0.0, 0.5, 1.0]   # the tip ahead and to the left of P
extra_tasks: [!RoverHeading {}, !ElbowAngle {joint: 2}]
motion:
  duration: 3.0                  # tau (s)
  time_scaling: quintic          # no step of the desired rate at either end
  end_effector_target: [0.995, 0.298]      # 60 cm ahead on the tip's line
  extra_task_target: [0.0, 2.1415926536]   # phi 0, psi = pi - 1 as at the start
weights:
  rover_rates: [1.0e-4, 1.0e-4, 1.0e-4]   # W_a: some damping, for the swings past singular arm poses
  arm_rates: [1.0e-4, 1.0e-4]
  nonholonomic: 1.0e6            # W_r: the rows of the post must not bend the no-slip row
  end_effector: [1.0, 1.0]
  extra_tasks: [1.0, 0.01]      # the elbow gives way to the rows of the post
feedback_gains: [0.0, 1.0, 1.0, 1.0, 1.0]
obstacles:
  - !Cylinder {name: post, radius: 0.02, length: 0.3, pose: {xyz: [0.65, 0.305, 0.15]}}
avoidance:
  safety_distance: 0.02          # m: d_s
  influence_distance: 0.12       # m: d_i
  max_weight: 30.0               # the rows' weight from d_s down: 30 times the tasks', no steeper
  gain: 1.0                      # 1/s: the fastest approach -k (d - d_s)
limits:                          # the swerve past the post within these, by one scaling of the command
  max_speed: 0.5                 # m/s
  max_joint_rates: [3.0, 3.0]    # rad/s
simulator_config:
  integration_scheme: runge_kutta3
  max_step_size: 0.01
  accuracy: 1.0e-6
  use_error_control: true
simulation_duration: 10.0
log_period: 0.01
