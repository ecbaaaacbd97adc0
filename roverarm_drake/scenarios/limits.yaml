# The paper's motion under rover and arm limits. Unlimited, the rover starts at
# 27.8 deg of steering and 0.35 m/s; here |gamma| <= 20 deg, |v| <= 0.3 m/s and
# |thetadot_k| <= 4 rad/s. Rate limits scale the whole command by one factor
# (its direction in task space is kept), the steering limit clips gamma.
# limits_qp.yaml solves the same weighted problem as a QP with the limits as
# inequalities instead.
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
feedback_gains: [0.0, 1.0, 1.0, 1.0, 1.0]
limits:
  max_speed: 0.3
  max_steering_angle: 0.3490658504
  max_joint_rates: [4.0, 4.0]
simulator_config:
  integration_scheme: runge_kutta3
  max_step_size: 0.01
  accuracy: 1.0e-6
  use_error_control: true
simulation_duration: 3.0
log_period: 0.01
success:                         # the limits hold back the motion: it ends near, not at, its targets
  tolerance: 0.02                # m or rad: every task within 2 cm / 20 mrad at 3 s
  within_limits: true            # and every limit holds at every sample
