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
      sigma_scale: 0.1  # Table 4 has 1e-4: with the physics term capped at 10 eps, that moves x_t by ~1e-5 (docs/results_log.md)
      kappa: 1.0e+4
      gamma: 0.001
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
      t_max: 400
      t_min: 0
      delta_t: 100
      mcmc_steps: 2
      sigma_scale: 0.1  # Table 4 has 1e-4: with the physics term capped at 10 eps, that moves x_t by ~1e-5 (docs/results_log.md)
      kappa: 1.0e+4
      gamma: 0.001
      renorm_scale: 10.0
  standard:
    # quick's simulation and robotizing with Table 3's top-k, buffer and batch; Eq. 5's paired rule at 12 samples
    # a condition (132 evaluations a run); co-design from t = 200 every 50 (K = 2) on the fill map, crawling's window
    # (docs/results_log.md, "Table 1 by `diffusebot table` on one machine"). Cells of 20 seeds, 2-core AMD EPYC, fp32:
    # none 2.5 min, EO 14.7 min (its embed-opt run included), EO + CD 8.7 min; a Table 2 baseline cell 6.2-10.0 min.
    sim: {frames: 100, substeps: 17, dt: 2.0e-4, dx: 0.01, particles_per_cell: 2}  # measured: docs/BENCHMARKS.md
    baseline: {inits: 2}  # `baseline`: best of 2 initialisations (one costs ~11 rollouts with gradients); `table` runs one per seed
    robotize: {grid_resolution: 64, sap_iterations: 0}  # plain DPSR: SAP's Adam steps move the surface ~20x as much as the sample (docs/results_log.md)
    prior: {sampler: ddpm, steps: 128, precision: fp32}  # DDIM loses legs with our prior: docs/MODEL_CARD.md
    embed_opt:
      # 6 epochs x 12 samples a condition, Eq. 5's paired rule: about 132 robotize + simulate evaluations
      epochs: 6
      buffer_size: 600  # Table 3
      min_buffer_size: 12
      samples_per_epoch: 12
      train_iters_per_epoch: 4
      top_k: 6
      batch_size: 6
      learning_rate: 0.05
      accept: paired  # Eq. 5's step kept only when 12 paired samples say it gains (docs/results_log.md, "Steps sized by evidence")
    codesign:
      # From t = 200 every 50 on the fill map with sigma_scale 1.0, as crawling's (docs/results_log.md, "Table 1 drawn on one
      # machine" and "Table 1 by `diffusebot table` on one machine"), with three times the physics term (kappa 3e4 capped
      # at 30 RMS(eps), not 1e4 at 10): on seeds 20-39 +0.0139 [+0.0060, +0.0218] (p = 0.0012, n = 20) and ahead of a
      # random direction of its norm by +0.0228; on Table 1's seeds 0-19 +0.0044 (p = 0.28); over both +0.0092
      # [+0.0039, +0.0144] (p = 0.0014, n = 40) (docs/results_log.md, "Co-design's physics push on hurdling")
      t_max: 200
      t_min: 0
      delta_t: 50
      mcmc_steps: 2
      sigma_scale: 1.0
      kappa: 3.0e+4
      gamma: 0.001
      renorm_scale: 30.0
      gradient_map: fill
