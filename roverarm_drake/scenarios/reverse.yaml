# Reverse driving. The end-effector target lies 35 cm behind the rover, which
# faces away from it: the least-cost motion drives backwards (v < 0). The
# steering limit of 0.09 rad (5.2 deg) is below the 5.66 deg the unlimited
# run steers, so it binds, in reverse. The rover reverses its direction only
# above 1 mm/s, so it does not chatter between forward and reverse near v = 0.
robot:
  rover_length: 0.20
  link_lengths: [0.10, 0.10]
initial_configuration: [0.0, 0.0, 0.0, -1.3089969390, 2.6179938780]
extra_tasks: [!RoverHeading {}, !ElbowAngle {joint: 2}]
motion:
  duration: 2.0
  end_effector_target: [-0.35, 0.08]
  extra_task_target: [0.2, 1.5707963268]
weights:
  rover_rates: [0.0, 0.0, 0.0]
  arm_rates: [0.0, 0.0]
  nonholonomic: 1.0
  end_effector: [1.0, 1.0]
  extra_tasks: [1.0, 1.0]
feedback_gains: [0.0, 1.0, 1.0, 1.0, 1.0]
limits:
  max_steering_angle: 0.09
simulator_config:
  integration_scheme: runge_kutta3
  max_step_size: 0.01
  accuracy: 1.0e-6
  use_error_control: true
simulation_duration: 4.0
log_period: 0.01
success:                         # the steering limit slows the heading's last correction
  task_tolerances: [{task: RoverHeading, tolerance: 0.005}]   # rad: within 5 mrad at 4 s, the others 1 mm / 1 mrad
  within_limits: true            # and the steering limit holds, in reverse
