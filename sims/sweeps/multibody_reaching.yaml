# 40 random reaching tasks on the multibody plant (wheels on the ground, PD servos, SAP contact at a
# 1 ms step) with the physical motion settings of roverarm_drake/scenarios/paper_multibody.yaml: a
# quintic time scaling over 2 s, K = 5/s, the controller sampled at 100 Hz. Success needs every task
# within 5 mm / 5 mrad at 3 s; the report gives the rear axle's slip. Run with:
#   roverarm-drake sweep sims/sweeps/multibody_reaching.yaml --out results/multibody_reaching --markdown docs/sweeps.md
generator: reaching
reaching: {motion_duration: 2.0, time_scaling: quintic, feedback_gain: 5.0, log_period: 0.02, sample_period: 0.01}
samples: 40
seed: 0
plant: multibody
tolerance: 5.0e-3
simulation_duration: 3.0
max_steps: 4000                 # 3 s at the plant's 1 ms step is 3000 steps
variants:
  dls: {}
  dls_robust:
    controller.singularity_robust: {threshold: 0.02, max_damping: 1.0e-3}
