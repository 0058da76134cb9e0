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
      sigma_scale: 0.1  # Table 4 has 1e-4: with the physics term capped at 10 eps, that moves x_t by ~1e-5 (RESULTS)
      kappa: 1.0e+4
      gamma: 0.01
      renorm_scale: 10.0
  quick:
    # CPU-sized: the stages fill these in as they are measured on a 2-core machine.
    sim: {frames: 100, substeps: 17, dt: 2.0e-4, dx: 0.01, particles_per_cell: 2}  # measured: docs/BENCHMARKS.md
    baseline: {inits: 2}  # `baseline`: best of 2 initialisations (one costs ~11 rollouts with gradients); `table` runs one per seed
    robotize: {grid_resolution: 64, sap_iterations: 0}  # plain DPSR: SAP's Adam steps move the surface ~20x as much as the sample (RESULTS)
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
      # every 100 did not (p = 0.96). docs/RESULTS.md, 970eba4. Same cost: 5 co-design times of K = 2 steps.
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
    # quick, with embedding optimisation at 4x its samples per epoch and Table 3's top-k, buffer and batch.
    # Table 1's cells at this profile (n = 20, 2 cores, uncontended; docs/RESULTS.md, ninth session; reproduced bit for bit in the tenth): none 0.9 min, EO 5.3 min, EO + CD 12.6 min.
    # Table 2 at this profile: a baseline cell of 20 attempts 4.4-10.5 min (eleventh session).
    # Table 5: MT 0.9 min, FT 6.4 min; the ablations: post-hoc 8.0, t_max 100 9.8, t_max 400 18.4 min.
    # Against the null condition (docs/RESULTS.md, 57ad28c): landing significantly ahead in 2 of 3 runs (p < 1e-4),
    # crawling in 1 of 3 (p = 0.025; all 3 ahead by mean). An EO run then took 8-15 min on 2 cores.
    # With embed_opt.accept=paired, samples_per_epoch=12, min_buffer_size=12 (132 evaluations; docs/RESULTS.md,
    # "Steps sized by evidence"): landing ahead in 3 of 3 runs with the shipped prior and with prior v2;
    # crawling in 1 of 3 with either prior (none behind); at 70631b2, which undoes Adam's moments with a step,
    # landing 3 of 3 and crawling 2 of 3 with the shipped prior.
    # With 48 samples per condition (528 evaluations, ~18 min a run): crawling 1 of 3, level with 12 (ninth session).
    # Co-design as quick (Table 4's K = 5 from t = 400 every 50 would cost 4.5x per sample).
    sim: {frames: 100, substeps: 17, dt: 2.0e-4, dx: 0.01, particles_per_cell: 2}  # measured: docs/BENCHMARKS.md
    baseline: {inits: 2}  # `baseline`: best of 2 initialisations (one costs ~11 rollouts with gradients); `table` runs one per seed
    robotize: {grid_resolution: 64, sap_iterations: 0}  # plain DPSR: SAP's Adam steps move the surface ~20x as much as the sample (RESULTS)
    prior: {sampler: ddpm, steps: 128}  # DDIM loses legs with our prior: docs/MODEL_CARD.md
    embed_opt:
      # 6 epochs x 24 samples: about 144 robotize + simulate evaluations
      epochs: 6
      buffer_size: 24
      min_buffer_size: 24
      samples_per_epoch: 24
      train_iters_per_epoch: 4
      top_k: 6
      batch_size: 6
      learning_rate: 0.05
    codesign:
      # From t = 200 (Fig. 6's sweet spot) every 50, on the fill map, with sigma_scale 1.0 (Table 4 has 1e-4): here
      # the simulator's gradient beats a random direction of its size, +0.015 (p = 0.003, n = 20), and t_max 400
      # every 100 did not (p = 0.96). docs/RESULTS.md, 970eba4. Same cost: 5 co-design times of K = 2 steps.
      t_max: 200
      t_min: 0
      delta_t: 50
      mcmc_steps: 2
      sigma_scale: 1.0
      kappa: 1.0e+4
      gamma: 0.01
      renorm_scale: 10.0
      gradient_map: fill
