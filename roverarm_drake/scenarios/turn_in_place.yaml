# A differential drive that must turn in place: the heading goes from 0 to 90 deg while the
# end-effector target is where the tip is after the whole robot turns 90 deg about P, and the
# elbow holds its angle. With the arm over the axle (axle_offset d = 0) the rover can do it
# without moving P: v stays 0 and omega carries the whole motion. A car-like rover cannot
# (its phidot is v sin(gamma) / l).
robot:
  drive: !DifferentialDrive {axle_offset: 0.0, track_width: 0.3, wheel_radius: 0.05}
  link_lengths: [0.10, 0.10]
initial_configuration: [0.30, 0.15, 0.0, -1.3089969390, 2.6179938780]
extra_tasks: [!RoverHeading {}, !ElbowAngle {joint: 2}]
motion:
  duration: 1.0
  end_effector_target: [0.30, 0.2017638090]        # P + (0, x_hat_e): the tip turned 90 deg about P
  extra_task_target: [1.5707963268, 0.5235987756]   # phi 90 deg, psi held at 30 deg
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
