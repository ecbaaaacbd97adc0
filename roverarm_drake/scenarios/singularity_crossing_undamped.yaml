# The path of singularity_crossing.yaml without singularity-robust damping
# (W_v = 0): as the tip reaches the vehicle's lateral axis J turns singular
# and the run stops with a message naming the time and the configuration;
# the trajectory up to there is still written; the stop is what the scenario
# expects (success.expect_stop), so it exits 0 and says why.
robot:
  rover_length: 0.20
  link_lengths: [0.10, 0.10]
initial_configuration: [0.30, 0.15, 0.0, -1.3089969390, 2.6179938780]
extra_tasks: [!RoverHeading {}, !ElbowAngle {joint: 2}]
motion:
  duration: 1.0
  end_effector_target: [0.40, 0.21]
  extra_task_target: [0.0, 0.5235987756]
weights:
  rover_rates: [0.0, 0.0, 0.0]
  arm_rates: [0.0, 0.0]
  nonholonomic: 1.0
  end_effector: [1.0, 1.0]
  extra_tasks: [1.0, 1.0]
feedback_gains: [0.0, 0.1, 0.1, 0.0, 0.0]
simulator_config:
  integration_scheme: runge_kutta3
  max_step_size: 0.01
  accuracy: 1.0e-6
  use_error_control: true
simulation_duration: 2.0
log_period: 0.01
success:                         # what the damping prevents: this run is expected to stop
  expect_stop: singular_jacobian
