# limits.yaml with controller.solver qp: the weighted problem of eq. 25 as a QP
# (Drake MathematicalProgram) with the limits as inequalities and the
# non-holonomic row as an equality.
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
controller:
  solver: qp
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
  tolerance: 0.005               # m or rad: every task within 5 mm / 5 mrad at 3 s
  within_limits: true            # and every limit holds at every sample
