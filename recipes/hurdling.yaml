# Recipe for the hurdling task. `diffusebot recipe hurdling` prints it resolved, with help text.
task: hurdling
setup:
  # Appendix: a 0.01 x 0.03 x 0.12 obstacle 0.07 in front of the robot; 2 groups along x, fibres
  # parallel to gravity; actuation ramps from (0, 0) to (1.0, 0.3) over frames 0-30, zero afterwards
  # (first value: the actuator closer to the obstacle).
  workspace: [0.08, 0.08, 0.08]
  initial_velocity: [0.0, 0.0, 0.0]
  obstacle_size: [0.01, 0.03, 0.12]
  obstacle_distance: 0.07
  actuator_groups: 2
  actuator_axes: x
  fibre_direction: [0.0, 1.0, 0.0]
  controller:
    kind: sequence
    segments:
      - {start_frame: 0, end_frame: 30, start_values: [0.0, 0.0], end_values: [1.0, 0.3]}

profiles:
  paper:
    # The paper's numbers: Table 3 (embedding optimisation), Table 4 (diffusion as co-design).
    sim: {frames: 100, substeps: 17, dt: 2.0e-4, dx: 0.005, particles_per_cell: 2}  # ~8x the quick particles
    baseline: {inits: 20}  # `baseline`: best of 20 random initialisations (Table 2); `table` runs one per seed, n seeds
    robotize: {grid_resolution: 128, sap_iterations: 20, dpsr_sigma: 4.0}
    prior: {sampler: ddpm, steps: 128}
    embed_opt:
      buffer_size: 600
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
      gamma: 0.001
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
      t_max: 400
      t_min: 0
      delta_t: 100
      mcmc_steps: 2
      sigma_scale: 0.1  # Table 4 has 1e-4: with the physics term capped at 10 eps, that moves x_t by ~1e-5 (RESULTS)
      kappa: 1.0e+4
      gamma: 0.001
      renorm_scale: 10.0
  standard:
    # quick, with embedding optimisation at 4x its samples per epoch and Table 3's top-k, buffer and batch.
    # Table 1's cells at this profile (n = 20, 2 cores, uncontended; docs/RESULTS.md, ninth session; reproduced bit for bit in the tenth): none 0.7 min, EO 5.3 min, EO + CD 10.1 min.
    # Table 2 at this profile: a baseline cell of 20 attempts 5.5-9.9 min (twelfth session).
    # Against the null condition (docs/RESULTS.md, 57ad28c): landing significantly ahead in 2 of 3 runs (p < 1e-4),
    # crawling in 1 of 3 (p = 0.025; all 3 ahead by mean). About 8-15 min per EO run on 2 cores.
    # Co-design as quick (Table 4's K = 5, delta_t = 50 would cost 4.5x per sample).
    sim: {frames: 100, substeps: 17, dt: 2.0e-4, dx: 0.01, particles_per_cell: 2}  # measured: docs/BENCHMARKS.md
    baseline: {inits: 2}  # `baseline`: best of 2 initialisations (one costs ~11 rollouts with gradients); `table` runs one per seed
    robotize: {grid_resolution: 64, sap_iterations: 0}  # plain DPSR: SAP's Adam steps move the surface ~20x as much as the sample (RESULTS)
    prior: {sampler: ddpm, steps: 128}  # DDIM loses legs with our prior: docs/MODEL_CARD.md
    embed_opt:
      # 6 epochs x 24 samples: about 144 robotize + simulate evaluations
      epochs: 6
      buffer_size: 600  # Table 3
      min_buffer_size: 24
      samples_per_epoch: 24
      train_iters_per_epoch: 4
      top_k: 6
      batch_size: 6
      learning_rate: 0.05
    codesign:
      t_max: 400
      t_min: 0
      delta_t: 100
      mcmc_steps: 2
      sigma_scale: 0.1  # Table 4 has 1e-4: with the physics term capped at 10 eps, that moves x_t by ~1e-5 (RESULTS)
      kappa: 1.0e+4
      gamma: 0.001
      renorm_scale: 10.0
