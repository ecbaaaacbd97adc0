# PAL Robotics' TIAGo (example-robot-data's tiago_no_hand.urdf: no gripper) on its own differential drive,
# reaching a 6-D pose 1.5 m behind and 1.5 m to the left of where its base starts: the tool frame
# (arm_tool_link) at 1.2 m height, its x axis level and pointing 135 deg from the start heading, its z axis up.
# The base must reverse, turn and drive while the torso lift and the 7 arm joints move (head locked at 0).
# Controlled: torso_lift_joint (prismatic, m) and arm_1..7_joint; their position and velocity limits are the
# file's (no limits: entry for them). Needs `pip install ".[robots]"` (example-robot-data).
robot:
  # From the file's wheel joints: wheel_left/right_joint at y = +/-0.2022 m from base_link (track 0.4044 m),
  # their links' collision cylinders of radius 0.0985 m, the axle under base_link's origin (d = 0).
  drive: !DifferentialDrive {axle_offset: 0.0, track_width: 0.4044, wheel_radius: 0.0985}
  arm: !ModelArm
    file: package://example-robot-data/robots/tiago_description/robots/tiago_no_hand.urdf
    base_frame: base_link
    tip_frame: arm_tool_link
    joints: [torso_lift_joint, arm_1_joint, arm_2_joint, arm_3_joint, arm_4_joint, arm_5_joint, arm_6_joint, arm_7_joint]
    mount: {xyz: [0.0, 0.0, 0.0985]}   # base_link above P: the file's base_footprint_joint (z = wheel radius)
    tip_task: pose
# q = [x_P, y_P, phi, torso_lift_joint (m), arm_1..7_joint (rad)]: the torso half up, the hand in front at 0.9 m.
initial_configuration: [0.0, 0.0, 0.0, 0.20, 0.9, 0.2, -1.5, 1.8, 0.0, -0.4, 0.0]
extra_tasks: []
motion:
  duration: 10.0
  # x_e, y_e, z_e (m), then the rotation vector of R_WT (rad): 3 pi / 4 about the vertical.
  end_effector_target: [-1.5, 1.5, 1.2, 0.0, 0.0, 2.356194490192345]
  extra_task_target: []
  time_scaling: quintic
weights:
  rover_rates: [1.0e-4, 1.0e-4, 1.0e-4]
  # The torso's rate costs 30 times an arm joint's: it lifts the hand a little, well inside its 0.07 m/s.
  arm_rates: [3.0e-3, 1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4]
  nonholonomic: 1.0e+8           # W_r / W_v = 1e12: eq. 25 keeps the no-slip row to round-off (1e-12 m/s)
  end_effector: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
  extra_tasks: []
feedback_gains: [0.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0]
controller: {solver: dls}        # eq. 25, scaled into the limits: the file's joint limits and the wheels'
limits:
  max_wheel_speed: 10.152284264  # rad/s: the file's velocity limit of wheel_left/right_joint
simulator_config:
  integration_scheme: runge_kutta3
  max_step_size: 0.01
  accuracy: 1.0e-6
  use_error_control: true
simulation_duration: 10.0        # the end is tau: the criterion judges the pose at the motion's end
log_period: 0.01
success:
  tolerance: 0.001               # m and rad: the tool point within 1 mm, each orientation axis within 1 mrad
  within_limits: true            # the file's joint limits (torso included) and the wheel speeds at every sample
