# Planar tip-only reaching among random obstacles: 300 tasks of reaching_planar.yaml's kind (a 1-3 link
# arm on a 10-40 cm car-like rover, the tip's target anywhere within 1 m of P), each with two upright
# cylinders of 2 to 5 cm radius near the straight line of the tip's motion (roverarm_drake/apps/study/reaching.py,
# reaching.obstacles: centres between 30 % and 90 % of the way from the start tip to the target, up to
# 30 cm across it), at least 5 cm clear of the robot's start and of the target. The same cylinders under
# every variant. tip_only: configuration control without avoidance (the distances logged: a run whose
# signed distance falls below zero fails as a collision); tip_only_avoiding: the distance rows of eq. 25
# (docs/obstacles.md), the no-slip row weighted 1e6 as in obstacle_course.yaml so that the rows do not bend
# it; tip_only_qp_limits_avoiding: the QP with steering and speed limits and the velocity dampers;
# holistic_limits_avoiding: Haviland et al.'s QP (docs/baselines.md) with NEO's dampers on the tip alone,
# servoing to the target as a set-point within the same drive limits as the QP. Success as in
# reaching_planar.yaml: the tip within 2 cm within 10 s, no collision; the rows also give the project's
# 1 mm. A run ends once its tip has stayed within 1 mm for 0.25 s after its motion, when it makes no
# progress for 3 s (a robot held at an obstacle, or one whose detour raises its error), or stalls.
# Run with:
#   roverarm-drake sweep sims/sweeps/reaching_obstacles.yaml --out results/reaching_obstacles --workers 2 --markdown docs/sweeps.md
generator: reaching
reaching:
  mode: tip_only
  motion_duration: 2.0
  target_radius: 1.0
  obstacles: {count: 2, radius: [0.02, 0.05], along: [0.3, 0.9], lateral: 0.3, clearance: 0.05}
samples: 300
seed: 0
plant: kinematic
tolerance: 0.02                 # Holistic's success: the tip within 2 cm ...
simulation_duration: 10.0       # ... within 10 s
strict_tolerance: 1.0e-3        # the project's 1 mm, reported beside it
judged: end_effector            # the tip: a tip-only scenario's soft tasks are no requirement
hold_time: 0.25
no_progress_time: 3.0           # a detour round a cylinder raises the error for a while
max_steps: 3000                 # as reaching_planar.yaml; a run whose pace would pass it stops sooner (stalled)
variants:
  tip_only: {}                                           # eq. 25 (dls) with the soft tasks, avoidance off
  tip_only_avoiding:                                     # the same with the distance rows
    avoidance.enabled: true
    weights.nonholonomic: 1.0e+6
  tip_only_qp_limits_avoiding:                           # the QP with limits and velocity dampers
    controller.solver: qp
    limits: {max_steering_angle: 0.6, max_speed: 0.3}
    avoidance.enabled: true
  holistic_limits_avoiding:                              # Haviland et al.'s QP with NEO's dampers, tip alone,
    controller.solver: holistic                          # servoing to the target as a set-point, within the
    motion.time_scaling: step                            # qp variant's drive limits (their code bounds every
    weights.extra_tasks: [0.0]                           # velocity; unbounded, a set-point 1 m off asks for
    limits: {max_steering_angle: 0.6, max_speed: 0.3}    # tens of m/s and the integrator stalls)
    avoidance.enabled: true
paired: [tip_only, tip_only_avoiding]
