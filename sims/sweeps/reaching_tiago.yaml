# Spatial reaching on TIAGo (roverarm_drake/scenarios/tiago_reach.yaml's robot: its differential drive, torso
# lift and 7-joint arm, the file's joint position and velocity limits). 500 random tasks drawn as Holistic and
# MMC draw theirs (roverarm_drake/apps/study/spatial_reaching.py): the target is the tool frame's pose at a
# random configuration within the joint limits (0.1 rad or m inside each) with the base anywhere in a disc of
# 1.5 m around the start; the start is another random configuration. Only the tip's 6-D pose is prescribed;
# configuration control gives the redundancy to a joint-limit-margin soft task with W_v damping, reached
# along a quintic in 2.5 s, and clamps a joint that would cross its position limit (limits.clamp_joints).
# The baselines get the tip rows alone (their own redundancy resolution: weights.extra_tasks 0), and
# holistic servoes to the target as a set-point (motion.time_scaling: step), as its authors' loop does.
# Success as Holistic defines it: the tip within 2 cm (and each entry of the orientation error
# log(R R_target^T) within 0.02 rad) within 10 s simulated; the rows also give the project's 1 mm / 1 mrad.
# A run ends once its tip has stayed within 1 mm for 0.25 s after its motion, or when it stalls; a run that
# makes no progress for a while runs on (an arm held at a joint limit may still get free before 10 s).
# Run with:
#   roverarm-drake sweep sims/sweeps/reaching_tiago.yaml --out results/reaching_tiago --workers 2 --markdown docs/sweeps.md
generator: spatial_reaching
spatial_reaching: {robot: tiago_reach, base_radius: 1.5, motion_duration: 2.5, feedback_gain: 5.0}
samples: 500
seed: 0
plant: kinematic
tolerance: 0.02                 # Holistic's success: the tip within 2 cm (and 0.02 rad) ...
simulation_duration: 10.0       # ... within 10 s
strict_tolerance: 1.0e-3        # the project's 1 mm / 1 mrad, reported beside it
judged: end_effector            # the tip's pose: the soft tasks are no requirement
hold_time: 0.25
max_steps: 10000                # 1000 steps a second: the pace rule (stalled) ends only runs whose steps collapse
variants:
  tip_only:                                     # configuration control: eq. 25 (dls), joints clamped at their
    limits.clamp_joints: true                   # position limits, the command scaled into the rate limits
  tip_only_qp_limits:                           # the QP with the file's limits as constraints, the no-slip row an equality
    controller.solver: qp
    weights.nonholonomic: 1.0                   # (1e8 is for eq. 25's weighted row; the QP holds it exactly)
  holistic:                                     # Haviland et al.'s QP (docs/baselines.md) on the tip alone,
    controller.solver: holistic                 # servoing to the target as a set-point
    motion.time_scaling: step
    weights.extra_tasks: [0.0]
  diffik:                                       # Drake's DoDifferentialInverseKinematics on the tip alone
    controller.solver: diffik                   # (its own joint centering in the null space)
    weights.extra_tasks: [0.0]
paired: [tip_only, holistic]
