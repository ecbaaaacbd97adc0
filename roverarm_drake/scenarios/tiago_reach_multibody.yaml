# tiago_reach.yaml's reach on the multibody plant with TIAGo's own base (`multibody.own_base`): the whole
# example-robot-data tiago_no_hand.urdf is the MultibodyPlant, base_link floating on the ground on its own two
# drive wheels and four casters. Contact spheres replace the file's collision shapes of those links (the wheels'
# cylinders of radius 0.0985 m, the casters' spheres of radius 0.025 m); the rest of the model has no collision
# geometry. The wheel joints are speed servos on the differential drive's set-points of the controller's
# (v, omega); the torso lift and the 7 arm joints follow the controller's rates, the head is held at 0, all
# gravity compensated. Controller at 100 Hz, plant at 1 kHz, logged at 50 Hz. Needs `pip install ".[robots]"`.
plant: multibody
robot:
  # The file's wheels, checked when the plant is built: wheel_left/right_joint at y = +/-0.2022 m from base_link
  # (track 0.4044 m), radius 0.0985 m (their collision cylinders), the axle under base_link's origin (d = 0).
  drive: !DifferentialDrive {axle_offset: 0.0, track_width: 0.4044, wheel_radius: 0.0985}
  arm: !ModelArm
    file: package://example-robot-data/robots/tiago_description/robots/tiago_no_hand.urdf
    base_frame: base_link
    tip_frame: arm_tool_link
    joints: [torso_lift_joint, arm_1_joint, arm_2_joint, arm_3_joint, arm_4_joint, arm_5_joint, arm_6_joint, arm_7_joint]
    mount: {xyz: [0.0, 0.0, 0.0985]}   # base_link above P: the file's base_footprint_joint (z = wheel radius)
    tip_task: pose
# q = [x_P, y_P, phi, torso_lift_joint (m), arm_1..7_joint (rad)]: tiago_reach.yaml's start.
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
  arm_rates: [3.0e-3, 1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4]
  nonholonomic: 1.0e+8
  end_effector: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
  extra_tasks: []
feedback_gains: [0.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0]
controller: {solver: dls, sample_period: 0.01}   # eq. 25 scaled into the file's joint limits and the wheels'
limits:
  max_wheel_speed: 10.152284264  # rad/s: the file's velocity limit of wheel_left/right_joint
simulator_config:                # used by the kinematic plant; the multibody plant steps at multibody.time_step
  integration_scheme: runge_kutta3
  max_step_size: 0.01
  accuracy: 1.0e-6
  use_error_control: true
simulation_duration: 11.0        # tau + 1 s
log_period: 0.02
multibody:
  time_step: 0.001
  friction: 1.0                  # the drive wheels on the ground
  # The file's casters are fixed (no swivel joint): balls that must not resist sliding sideways as swivel
  # casters do not; at 0.01 their drag (they carry about 65 % of the 66 kg) makes the axle slip 2 %.
  caster_friction: 0.001
  drive_gains: {p: 0.0, d: 20.0} # each wheel's speed loop (N m s/rad)
  arm_gains: {p: 1000.0, d: 50.0} # torso (N/m, N s/m), arm and head joints (N m/rad, N m s/rad), gravity compensated
  max_slip_ratio: 0.01           # a success keeps the axle's lateral / forward speed within 1 %
  own_base:
    wheels: [wheel_left_joint, wheel_right_joint]
    casters: [caster_front_left_2_link, caster_front_right_2_link, caster_back_left_2_link, caster_back_right_2_link]
success:                         # and the slip ratio above
  tolerance: 0.002               # m and rad, 1 s after the motion: each tool point axis within 2 mm, each orientation axis within 2 mrad
  max_tracking_error: 0.01       # m: the tool point within 1 cm of its desired position during the motion
