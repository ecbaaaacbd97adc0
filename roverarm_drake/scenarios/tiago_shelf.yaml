# PAL Robotics' TIAGo (example-robot-data's tiago_no_hand.urdf) on its differential drive reaches into an
# open shelf box in front of it: the tool point (arm_tool_link) from in front of the torso at 0.91 m height
# to the middle of the shelf's compartment (x 0.85..1.25 m, y -0.25..0.25 m, z 0.55..0.85 m, open towards
# the robot), by the distance rows of docs/obstacles.md between the links' collision shapes (the file's
# primitives, each .stl/.dae mesh replaced by its oriented bounding box) and the shelf's five boards.
# Needs `pip install ".[robots]"` (example-robot-data, trimesh, pycollada).
robot:
  drive: !DifferentialDrive {axle_offset: 0.0, track_width: 0.4044, wheel_radius: 0.0985}
  arm: !ModelArm
    file: package://example-robot-data/robots/tiago_description/robots/tiago_no_hand.urdf
    base_frame: base_link
    tip_frame: arm_tool_link
    joints: [torso_lift_joint, arm_1_joint, arm_2_joint, arm_3_joint, arm_4_joint, arm_5_joint, arm_6_joint, arm_7_joint]
    mount: {xyz: [0.0, 0.0, 0.0985]}   # base_link above P: the file's base_footprint_joint (z = wheel radius)
    tip_task: position
# q = [x_P, y_P, phi, torso_lift_joint (m), arm_1..7_joint (rad)]: tiago_reach's arm, the torso lower (the tool
# point at (0.63, 0.08, 0.76) m). On the straight line to the target the elbow (arm_4_link) runs into the right
# board's front edge without the rows (docs/obstacles.md); with them the arm keeps 2 cm off every board.
initial_configuration: [0.0, 0.0, 0.0, 0.05, 0.9, 0.2, -1.5, 1.8, 0.0, -0.4, 0.0]
extra_tasks: []
motion:
  duration: 8.0
  end_effector_target: [1.0, 0.0, 0.70]
  extra_task_target: []
  time_scaling: quintic
weights:
  rover_rates: [1.0e-4, 1.0e-4, 1.0e-4]
  arm_rates: [3.0e-3, 1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4]
  nonholonomic: 1.0e+8
  end_effector: [1.0, 1.0, 1.0]
  extra_tasks: []
feedback_gains: [0.0, 5.0, 5.0, 5.0]
obstacles:                       # the shelf's boards, 2 cm thick
  - !Box {name: shelf_bottom, size: [0.40, 0.54, 0.02], pose: {xyz: [1.05, 0.0, 0.54]}}
  - !Box {name: shelf_top, size: [0.40, 0.54, 0.02], pose: {xyz: [1.05, 0.0, 0.86]}}
  - !Box {name: shelf_left, size: [0.40, 0.02, 0.30], pose: {xyz: [1.05, 0.26, 0.70]}}
  - !Box {name: shelf_right, size: [0.40, 0.02, 0.30], pose: {xyz: [1.05, -0.26, 0.70]}}
  - !Box {name: shelf_back, size: [0.02, 0.54, 0.34], pose: {xyz: [1.26, 0.0, 0.70]}}
avoidance:
  safety_distance: 0.02          # m: d_s
  influence_distance: 0.10       # m: d_i
  max_weight: 1000.0
  gain: 2.0
controller: {solver: dls}
limits:
  max_wheel_speed: 10.152284264  # rad/s: the file's velocity limit of wheel_left/right_joint
simulator_config:                # fixed steps: the rows' steep weights make error control take tiny steps
  integration_scheme: runge_kutta3
  max_step_size: 0.01
  use_error_control: false
simulation_duration: 8.0         # the end is tau: the criterion judges the tip at the motion's end
log_period: 0.01
success:
  tolerance: 0.001
  within_limits: true
