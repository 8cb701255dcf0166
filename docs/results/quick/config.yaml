name: quick
data:
  sequences:
  - '00'
  - '01'
  - '02'
  - '03'
  - '04'
  - '05'
  - '06'
  - '07'
  - 08
  - 09
  - '10'
  - '22'
  - '23'
  - '24'
  - '25'
  - '27'
  - '28'
  - '29'
  train:
  - '00'
  - '01'
  - '02'
  - '03'
  - '05'
  - '06'
  - '07'
  - '22'
  - '23'
  - '24'
  - '25'
  - '27'
  - '28'
  - '29'
  test:
  - '04'
  - '10'
  val:
  - 08
  - 09
  held_out:
  - '11'
  - '12'
  - '13'
  - '14'
  - '16'
  - '17'
  - '18'
  unseen:
  - '30'
  - '31'
  - '32'
  - '33'
  - '34'
  - '35'
  train_speeds: []
  cache_only: true
  frames: 200
  kitti_root: null
  synthetic_root: null
  seed: 0
sensor:
  beams: 64
  fov_up: 2.0
  fov_down: -24.9
  azimuth_steps: 1024
  max_range: 120.0
  range_noise: 0.02
  dropout: 0.05
  rate_hz: 10.0
  motion_distortion: false
  elevation_error: 0.05
  azimuth_error: 0.05
  range_bias: 0.02
  unit_seed: 64
  detection_range: 50.0
  mixed_pixels: 0.5
  edge_jump: 0.5
encoding:
  height: 16
  width: 256
  fov_up: 2.0
  fov_down: -24.9
  max_range: 40.0
  normalization: inverse
  depth_dtype: uint8
  pointnet_points: 512
  pointnet_sampling: random
  grid_size:
  - 32
  - 32
  - 8
  grid_points: 4
  grid_extent:
  - -40.0
  - 40.0
  - -40.0
  - 40.0
  - -3.0
  - 3.0
model:
  width: 0.25
  translation: flownets_strided
train:
  epochs: 4
  batch_size: 32
  lr: 0.0003
  lr_step: 3
  lr_gamma: 0.5
  lr_schedule: step
  betas:
  - 0.9
  - 0.999
  k: 100.0
  dropout: 0.2
  reverse_aug: true
  mirror_aug: true
  skips:
  - 1
  skips_in_range: false
  yaw_aug: 0.0
  scale_aug: 0.0
  speed_balance: 0.0
  weight_decay: 0.0
  val_fraction: 0.1
  standardize: true
  num_workers: 0
  seed: 0
  seeds:
  - 0
  - 1
  - 2
  flownet_weights: null
  amp: true
  corruption_aug: []
  corruption_fraction: 0.5
eval:
  segment_lengths:
  - 100.0
  - 200.0
  - 300.0
  - 400.0
  - 500.0
  - 600.0
  - 700.0
  - 800.0
  icp_voxel_size: 1.0
  icp_max_range: 100.0
tables:
  subnetworks_alone: false
prior:
  sequences:
  - '10'
  skips:
  - 1
  - 2
  - 3
  - 4
  - 5
  - 6
  - 8
  scenarios:
  - braking
  - turns
  - featureless
  scenario_sequence: '10'
  scenario_frames: 170
  max_t_m: 0.5
  max_r_deg: 2.0
  fit: inliers
  trigger: 0.0
  margin: 0.02
  floor: 0.95
robustness:
  sequences:
  - '04'
  icp_frames: 150
  noise:
  - 0.1
  - 0.3
  dropout:
  - 0.6
  - 0.9
  beams:
  - 32
  - 16
  fog:
  - 60.0
  - 30.0
  motion:
  - 1
curve:
  held_out: []
  train: []
  pairs:
  - 175
  - 350
  - 700
  - 1393
  - 2786
  seeds:
  - 0
  - 1
  steps: 2091
  report: docs/results/curve
  notebook_trains: false
recipes:
  deeppco:
    batch_size: 16
    lr: 0.0006
    epochs: 3
    lr_step: 2
  deeppco_single_branch:
    batch_size: 16
    lr: 0.0006
    epochs: 3
    lr_step: 2
  deeppco_augmented:
    batch_size: 16
    lr: 0.0006
    epochs: 3
    lr_step: 2
  two_stream:
    reverse_aug: false
  resnet18:
    reverse_aug: false
  deepvo:
    reverse_aug: false
  pointnet:
    reverse_aug: false
    mirror_aug: false
    lr: 0.001
  pointgrid:
    reverse_aug: false
    mirror_aug: false
