# How often does each controller reach? 500 random reaching tasks (roverarm_drake/apps/study/reaching.py:
# a 1-3 link arm on a 10-40 cm rover moves its tip by up to 30 cm in x and y in 1 s, turns by up to
# 0.5 rad and bends each elbow by up to 0.3 rad; W_v = 0, J square), each run under four controllers
# on the kinematic plant for 3 s. Success: the run completes and every task is within 1 mm / 1 mrad
# at the end. Run with:
#   roverarm-drake sweep sims/sweeps/reaching_success.yaml --out results/reaching_success --markdown docs/sweeps.md
generator: reaching
samples: 500
seed: 0
plant: kinematic
tolerance: 1.0e-3
simulation_duration: 3.0
max_steps: 1000                 # 3x to 5x a normal run; a run whose step size collapses stops sooner (stalled)
variants:
  dls: {}                                    # eq. 25, stops at a singular J
  dls_robust:                                # singularity-robust damping near det J = 0
    controller.singularity_robust: {threshold: 0.02, max_damping: 1.0e-3}
  qp: {controller.solver: qp}                # the same least squares as a QP
  qp_limits:                                 # the QP with steering and speed limits
    controller.solver: qp
    limits: {max_steering_angle: 0.6, max_speed: 0.3}
paired: [dls, dls_robust]
