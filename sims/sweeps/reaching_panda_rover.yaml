# Spatial reaching with a Franka Panda on each drive: the car-like rover of roverarm_drake/scenarios/
# panda_on_rover.yaml and the differential drive of panda_on_diff_drive_multibody.yaml (run here on the
# kinematic plant), each with the file's joint limits. 300 random tasks drawn as Holistic and MMC draw theirs
# (roverarm_drake/apps/study/spatial_reaching.py): the target is the hand's pose at a random configuration
# within the joint limits (0.1 rad inside each) with the base anywhere in a disc of 1.5 m around the start;
# the start is another random configuration. The arm draws are the same on both drives (the same joints
# and limits), so the drives are compared task by task. Success as Holistic defines it: the tip within
# 2 cm (and 0.02 rad) within 10 s simulated; the rows also give the project's 1 mm / 1 mrad. The tip's
# target is reached along a quintic in 2.5 s; a run ends once its tip has stayed within 1 mm for 0.25 s after
# its motion, or when it stalls. Run with:
#   roverarm-drake sweep sims/sweeps/reaching_panda_rover.yaml --out results/reaching_panda_rover --workers 2 --markdown docs/sweeps.md
generator: spatial_reaching
spatial_reaching: {robot: panda_on_rover, base_radius: 1.5, motion_duration: 2.5, feedback_gain: 5.0}
samples: 300
seed: 0
plant: kinematic
tolerance: 0.02
simulation_duration: 10.0
strict_tolerance: 1.0e-3
judged: end_effector
hold_time: 0.25
max_steps: 10000                # 1000 steps a second: the pace rule (stalled) ends only runs whose steps collapse
variants:
  tip_only: {controller.solver: dls, limits.clamp_joints: true}   # eq. 25, joints clamped at their limits
  tip_only_qp_limits: {}                                          # car-like rover: panda_on_rover.yaml's QP with the limits
  holistic: {controller.solver: holistic, motion.time_scaling: step, weights.extra_tasks: [0.0]}
  diffik: {controller.solver: diffik, weights.extra_tasks: [0.0]}
  diff_drive_tip_only:
    spatial_reaching.robot: panda_on_diff_drive_multibody
    controller.solver: dls
    limits.clamp_joints: true
  diff_drive_tip_only_qp_limits:                                  # the differential drive's robot, the same QP
    spatial_reaching.robot: panda_on_diff_drive_multibody
    controller.solver: qp
  diff_drive_holistic:
    spatial_reaching.robot: panda_on_diff_drive_multibody
    controller.solver: holistic
    motion.time_scaling: step
    weights.extra_tasks: [0.0]
  diff_drive_diffik:
    spatial_reaching.robot: panda_on_diff_drive_multibody
    controller.solver: diffik
    weights.extra_tasks: [0.0]
paired: [tip_only_qp_limits, diff_drive_tip_only_qp_limits]
