# A Franka Panda (example-robot-data's panda.urdf, 7 joints) on the differential-drive physical rover
# (`--plant multibody`): its base welded to the chassis at the mount, its seven joints servoed on the
# controller's joint rates with gravity compensated, the gripper held open 2 cm. The hand's tool point
# (panda_hand_tcp) reaches from the ready posture to 35 cm above the ground ahead and to the left, the
# hand pointing down (tip_task: pose). The motion settings are diff_drive_multibody.yaml's: a quintic
# time scaling over 2 s, K = 5/s, the controller at 100 Hz, the plant at 1 kHz, the run logged at 50 Hz.
# Needs `pip install ".[robots]"` (example-robot-data). It also runs on the kinematic plant.
plant: multibody
robot:
  drive: !DifferentialDrive {axle_offset: 0.15, track_width: 0.5, wheel_radius: 0.1}
  arm: !ModelArm
    file: package://example-robot-data/robots/panda_description/urdf/panda.urdf
    base_frame: panda_link0
    tip_frame: panda_hand_tcp
    joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7]
    locked: {panda_finger_joint1: 0.02}   # the gripper open 2 cm (panda_finger_joint2 held at 0, as the model has it)
    mount: {xyz: [0.0, 0.0, 0.15]}        # on the chassis top, 15 cm above the ground
    tip_task: pose
# q = [x_f, y_f, phi, panda_joint1..7]: the Panda's ready posture, the hand pointing down.
initial_configuration: [0.0, 0.0, 0.0, 0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
extra_tasks: []
motion:
  duration: 2.0
  # x_e, y_e, z_e (m), then the rotation vector of R_WT (rad): pi about (1, 1, 0)/sqrt(2), i.e. Rz(pi/2) Rx(pi).
  end_effector_target: [0.9, 0.3, 0.35, 2.221441469079183, 2.221441469079183, 0.0]
  extra_task_target: []
  time_scaling: quintic
weights:
  rover_rates: [1.0e-4, 1.0e-4, 1.0e-4]
  arm_rates: [1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4]
  nonholonomic: 1.0
  end_effector: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
  extra_tasks: []
feedback_gains: [0.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0]
controller: {solver: qp, sample_period: 0.01}
limits:                          # the Panda's joint limits (panda.urdf), held by the QP
  max_joint_rates: [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61]
  joint_lower: [-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973]
  joint_upper: [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973]
simulator_config:                # used by the kinematic plant; the multibody plant steps at multibody.time_step
  integration_scheme: runge_kutta3
  max_step_size: 0.01
  accuracy: 1.0e-6
  use_error_control: true
simulation_duration: 3.0         # tau + 1 s
log_period: 0.02
multibody:
  time_step: 0.001
  chassis_mass: 30.0             # kg: the Panda (18 kg) leans over the caster and the wheels
  wheel_mass: 1.0
  wheel_width: 0.04
  caster_radius: 0.02
  caster_offset: 0.4
  caster_friction: 0.01
  drive_gains: {p: 0.0, d: 20.0}
  arm_gains: {p: 1000.0, d: 50.0} # every Panda joint's servo (N m/rad, N m s/rad), gravity compensated
  max_slip_ratio: 0.01           # a success keeps the axle's lateral / forward speed within 1 %
success:                         # and the slip ratio above
  tolerance: 0.002               # m and rad, 1 s after the motion: each tool point axis within 2 mm, each orientation axis within 2 mrad
  max_tracking_error: 0.01       # m: the tool point within 1 cm of its desired position during the motion
