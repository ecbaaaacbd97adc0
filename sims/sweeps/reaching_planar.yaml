# Planar reaching with the redundancy free: 500 random tasks (roverarm_drake/apps/study/reaching.py), each
# a 1-3 link arm on a 10-40 cm car-like rover at a random pose, run under each variant on the kinematic
# plant. tip_only: only the tip's target is named, anywhere within 1 m of P (behind the rover, beyond
# the arm's reach), and the controller resolves the rest with the default soft tasks
# (roverarm_drake/model/reaching_tasks.py); fixed_tasks: the reaching_success.yaml tasks, heading and
# elbow angles prescribed (J square); holistic: Haviland et al.'s QP (docs/baselines.md) on the same
# tip-only tasks, its soft task's weight 0 (it has its own base-angle term). Success as Holistic defines it: the tip within 2 cm within 10 s
# simulated; the rows also give the project's 1 mm. A run ends once its tip has stayed within 1 mm for
# 0.25 s after its motion, or when it makes no progress for 1 s, or stalls. Run with:
#   roverarm-drake sweep sims/sweeps/reaching_planar.yaml --out results/reaching_planar --workers 2 --markdown docs/sweeps.md
generator: reaching
reaching: {mode: tip_only, motion_duration: 2.0, target_radius: 1.0}
samples: 500
seed: 0
plant: kinematic
tolerance: 0.02                 # Holistic's success: the tip within 2 cm ...
simulation_duration: 10.0       # ... within 10 s
strict_tolerance: 1.0e-3        # the project's 1 mm, reported beside it
judged: end_effector            # the tip: a tip-only scenario's soft tasks are no requirement
hold_time: 0.25
no_progress_time: 1.0
max_steps: 3000                 # 6x to 20x a normal run; a run whose pace would pass it stops sooner (stalled)
variants:
  fixed_tasks: {reaching.mode: fixed_tasks, reaching.motion_duration: 1.0}   # heading and elbows fixed, J square
  tip_only: {}                                                              # eq. 25 (dls) with the soft tasks
  tip_only_qp_limits:                                                       # the QP with steering and speed limits
    controller.solver: qp
    limits: {max_steering_angle: 0.6, max_speed: 0.3}
  holistic:                                                                 # Haviland et al.'s QP on the tip alone
    controller.solver: holistic                                             # (its own base-angle term, no soft task)
    weights.extra_tasks: [0.0]
paired: [fixed_tasks, tip_only]
