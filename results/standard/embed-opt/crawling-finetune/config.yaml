task: crawling
profile: standard
setup:
  workspace:
  - 0.08
  - 0.08
  - 0.08
  initial_velocity:
  - 0.0
  - 0.0
  - 0.0
  actuator_groups: 4
  actuator_axes: xz
  fibre_direction:
  - 0.0
  - 1.0
  - 0.0
  controller:
    kind: sine
    frequency_hz: 30.0
    amplitude: 0.3
    phases:
    - 1.5707963267948966
    - 4.71238898038469
    - 0.0
    - 3.141592653589793
    segments: []
sim:
  frames: 100
  substeps: 17
  dt: 0.0002
  dx: 0.01
  particles_per_cell: 2
  youngs_modulus: 100000.0
  poisson_ratio: 0.3
  density: 1000.0
  object_youngs_modulus: 200000.0
  object_density: 2000.0
  actuation_strength: 30000.0
  friction: 0.5
  gravity: -9.8
  dtype: float32
  arch: auto
robotize:
  grid_resolution: 64
  sap_iterations: 0
  sap_lr: 0.002
  lambda_mesh: 1.0
  lambda_target: 10.0
  inside_weight: 0.1
  kernel_alpha: 20.0
  normal_neighbours: 16
  normals: pca
  dpsr_sigma: 2.0
  outlier_z: 15.0
prior:
  weights: ''
  sampler: ddpm
  steps: 128
  guidance_scale: 3.0
  precision: fp32
embed_opt:
  epochs: 6
  buffer_size: 24
  min_buffer_size: 12
  samples_per_epoch: 12
  train_iters_per_epoch: 4
  top_k: 6
  train_on: topk
  baseline: none
  space: full
  rank: 16
  accept: paired
  accept_shrink: 0.5
  accept_margin: 0.0
  batch_size: 6
  learning_rate: 0.05
  finetune_learning_rate: 0.0001
codesign:
  t_max: 200
  t_min: 0
  delta_t: 50
  mcmc_steps: 2
  sigma_scale: 1.0
  kappa: 30000.0
  gamma: 0.01
  renorm_scale: 30.0
  gradient_map: fill
  reset_controller: false
  finetune_steps: 0
baseline:
  inits: 2
  steps: 0
  threshold: 0.5
  stiffness_range:
  - 0.5
  - 2.0
  lr_particle: 0.01
  lr_voxel: 0.01
  lr_implicit: 0.001
  lr_cppn: 0.001
  lr_diffaqua: 0.01
  voxel_particles: 4
  diffaqua_shapes:
  - quadruped
  - camel
  - horned
  - biped
  - turtle
  - ball
  - box
  - table
  diffaqua_points: 512
