# obstacle_course.yaml on the physical rover (`--plant multibody`): the paper's rover and arm drive the tip
# 60 cm ahead past a post on its straight line. The post is anchored contact geometry of the MultibodyPlant,
# and the plant's own SceneGraph answers the distances of the robot's collision primitives (docs/obstacles.md):
# their rows steer the arm and the rover around it, then the tip reaches its target.
plant: multibody                 # the CLI's plant unless --plant says otherwise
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
simulator_config:                # used by the kinematic plant; the multibody plant steps at multibody.time_step
  integration_scheme: runge_kutta3
  max_step_size: 0.01
  accuracy: 1.0e-6
  use_error_control: true
controller:
  sample_period: 0.01            # s: the multibody block samples the command at 100 Hz
simulation_duration: 10.0
log_period: 0.01
multibody:                       # the defaults of paper_multibody.yaml's rover
  time_step: 0.001               # s, MultibodyPlant discrete step
  arm_height: 0.09               # m, the arm's plane above the ground: avoidance.arm_height's
