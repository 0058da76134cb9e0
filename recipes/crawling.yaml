# Recipe for the crawling task. `diffusebot recipe crawling` prints it resolved, with help text.
task: crawling
setup:
  # Appendix: at rest on the ground; 4 k-means groups on the xz plane, fibres parallel to gravity;
  # four sines at 30 Hz, amplitude 0.3, phases 0.5pi, 1.5pi, 0, pi.
  workspace: [0.08, 0.08, 0.08]
  initial_velocity: [0.0, 0.0, 0.0]
  actuator_groups: 4
  actuator_axes: xz
  fibre_direction: [0.0, 1.0, 0.0]
  controller:
    kind: sine
    frequency_hz: 30.0
    amplitude: 0.3
    phases: [1.5707963267948966, 4.71238898038469, 0.0, 3.141592653589793]

profiles:
  paper:
    # The paper's numbers: Table 3 (embedding optimisation), Table 4 (diffusion as co-design).
    sim: {frames: 100, substeps: 17, dt: 2.0e-4, dx: 0.005, particles_per_cell: 2}  # ~8x the quick particles
    baseline: {inits: 20}  # `baseline`: best of 20 random initialisations (Table 2); `table` runs one per seed, n seeds
    robotize: {grid_resolution: 128, sap_iterations: 20, dpsr_sigma: 4.0}
    prior: {sampler: ddpm, steps: 128}
    embed_opt:
      buffer_size: 60
      min_buffer_size: 60
      samples_per_epoch: 60
      train_iters_per_epoch: 1
      top_k: 6
      batch_size: 6
    codesign:
      t_max: 400
      t_min: 0
      delta_t: 50
      mcmc_steps: 5
      sigma_scale: 0.1  # Table 4 has 1e-4: with the physics term capped at 10 eps, that moves x_t by ~1e-5 (docs/results_log.md)
      kappa: 1.0e+4
      gamma: 0.01
      renorm_scale: 10.0
  quick:
    # CPU-sized: the stages fill these in as they are measured on a 2-core machine.
    sim: {frames: 100, substeps: 17, dt: 2.0e-4, dx: 0.01, particles_per_cell: 2}  # measured: docs/BENCHMARKS.md
    baseline: {inits: 2}  # `baseline`: best of 2 initialisations (one costs ~11 rollouts with gradients); `table` runs one per seed
    robotize: {grid_resolution: 64, sap_iterations: 0}  # plain DPSR: SAP's Adam steps move the surface ~20x as much as the sample (docs/results_log.md)
    prior: {sampler: ddpm, steps: 128}  # DDIM loses legs with our prior: docs/MODEL_CARD.md
    embed_opt:
      # 6 epochs x 6 samples: about 36 robotize + simulate evaluations
      epochs: 6
      buffer_size: 12
      min_buffer_size: 6
      samples_per_epoch: 6
      train_iters_per_epoch: 4
      top_k: 3
      batch_size: 4
      learning_rate: 0.05
    codesign:
      # From t = 200 (Fig. 6's sweet spot) every 50, on the fill map, with sigma_scale 1.0 (Table 4 has 1e-4): here
      # the simulator's gradient beats a random direction of its size, +0.015 (p = 0.003, n = 20), and t_max 400
      # every 100 did not (p = 0.96). docs/results_log.md, 970eba4. Same cost: 5 co-design times of K = 2 steps.
      t_max: 200
      t_min: 0
      delta_t: 50
      mcmc_steps: 2
      sigma_scale: 1.0
      kappa: 1.0e+4
      gamma: 0.01
      renorm_scale: 10.0
      gradient_map: fill
  standard:
    # quick's simulation and robotizing with Table 3's top-k, buffer and batch; Eq. 5's paired rule at 12 samples
    # a condition (132 evaluations a run); co-design from t = 200 every 50 (K = 2) on the fill map, crawling's window
    # (docs/results_log.md, "Table 1 by `diffusebot table` on one machine"). Cells of 20 seeds, 2-core AMD EPYC, fp32
    # (the thirty-second session's recompute): none 1.8 min, EO 14.5 min (its embed-opt run included), EO + CD 12.2 min;
    # a Table 2 baseline cell 5.5-10.6 min. Table 5: MT 2.0 min, FT 8.8 min (its fine-tuning run included); the
    # ablations: post-hoc 8.0, t_max 100 10.0, t_max 400 15.3 min.
    sim: {frames: 100, substeps: 17, dt: 2.0e-4, dx: 0.01, particles_per_cell: 2}  # measured: docs/BENCHMARKS.md
    baseline: {inits: 2}  # `baseline`: best of 2 initialisations (one costs ~11 rollouts with gradients); `table` runs one per seed
    robotize: {grid_resolution: 64, sap_iterations: 0}  # plain DPSR: SAP's Adam steps move the surface ~20x as much as the sample (docs/results_log.md)
    prior: {sampler: ddpm, steps: 128, precision: fp32}  # DDIM loses legs with our prior: docs/MODEL_CARD.md
    embed_opt:
      # 6 epochs x 12 samples a condition, Eq. 5's paired rule: about 132 robotize + simulate evaluations
      epochs: 6
      buffer_size: 24
      min_buffer_size: 12
      samples_per_epoch: 12
      train_iters_per_epoch: 4
      top_k: 6
      batch_size: 6
      learning_rate: 0.05
      accept: paired  # Eq. 5's step kept only when 12 paired samples say it gains (docs/results_log.md, "Steps sized by evidence")
    codesign:
      # From t = 200 (Fig. 6's sweet spot) every 50, on the fill map, with sigma_scale 1.0 (Table 4 has 1e-4): here
      # the simulator's gradient beats a random direction of its size, +0.015 (p = 0.003, n = 20), and t_max 400
      # every 100 did not (p = 0.96). docs/results_log.md, 970eba4. Same cost: 5 co-design times of K = 2 steps.
      # Three times the physics term, as hurdling's (kappa 3e4 capped at 30 RMS(eps), not 1e4 at 10): over 1e4 at 10
      # +0.0099 (p = 0.076, n = 20) on seeds 20-39 and +0.0099 (p = 0.09) on Table 1's seeds 0-19; over both +0.0099
      # [+0.0023, +0.0175] (p = 0.013, n = 40) (docs/results_log.md, "Co-design's physics push on crawling")
      t_max: 200
      t_min: 0
      delta_t: 50
      mcmc_steps: 2
      sigma_scale: 1.0
      kappa: 3.0e+4
      gamma: 0.01
      renorm_scale: 30.0
      gradient_map: fill
