# A Franka Panda (example-robot-data's panda.urdf, 7 joints) on the paper's car-like rover, reaching a
# pick-like pose ahead and to the left: its tool point (panda_hand_tcp) from above the rover down to 25 cm
# above the ground, the hand pointing down and turned a quarter turn about the vertical. A full pose task
# (tip_task: pose): 6 end-effector rows, the orientation as a rotation vector, its error log(R_d R^T).
# The QP holds the no-slip row as an equality; needs `pip install ".[robots]"` (example-robot-data).
robot:
  rover_length: 0.50            # l, R to P (m)
  arm: !ModelArm
    file: package://example-robot-data/robots/panda_description/urdf/panda.urdf
    base_frame: panda_link0
    tip_frame: panda_hand_tcp
    joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7]
    locked: {panda_finger_joint1: 0.02}   # the gripper open 2 cm (its mimic finger follows)
    mount: {xyz: [0.0, 0.0, 0.30]}        # the arm's base 30 cm above P
    tip_task: pose
# q = [x_f, y_f, phi, panda_joint1..7]: the Panda's ready posture, the hand pointing down.
initial_configuration: [0.0, 0.0, 0.0, 0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
extra_tasks: []
motion:
  duration: 3.0
  # x_e, y_e, z_e (m), then the rotation vector of R_WT (rad): pi about (1, 1, 0)/sqrt(2), i.e. Rz(pi/2) Rx(pi).
  end_effector_target: [1.2, 0.5, 0.25, 2.221441469079183, 2.221441469079183, 0.0]
  extra_task_target: []
  time_scaling: quintic
weights:
  rover_rates: [1.0e-4, 1.0e-4, 1.0e-4]
  arm_rates: [1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4]
  nonholonomic: 1.0
  end_effector: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
  extra_tasks: []
feedback_gains: [0.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0]
controller: {solver: qp}          # holds the Panda's joint position and velocity limits of panda.urdf
simulator_config:
  integration_scheme: runge_kutta3
  max_step_size: 0.01
  accuracy: 1.0e-6
  use_error_control: true
simulation_duration: 4.0
log_period: 0.01
success:
  tolerance: 0.001               # m and rad: the tool point within 1 mm, each orientation axis within 1 mrad
  within_limits: true            # the Panda's joint positions and rates (panda.urdf's limits) at every sample
