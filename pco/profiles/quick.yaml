# quick (default): a laptop CPU, every table in under 30 minutes on 2 cores, install included.
# Every choice below was made on the validation tails of the training drives (docs/results/quick).
name: quick
data:
  sequences: ["00", "01", "02", "03", "04", "05", "06", "07", "08", "09", "10"]
  frames: 200                       # per synthetic sequence
sensor:
  azimuth_steps: 1024               # ~60k returns: two per pixel of a 16x512 image
encoding:
  height: 16
  width: 512                        # 0.7 deg columns
  max_range: 40.0                   # m: 0.16 m per depth level (120 m: 0.47 m); see below
  pointnet_points: 512
  grid_size: [32, 32, 8]
  grid_points: 4
model:
  width: 0.25                       # every channel count / 4: FlowNetS 32.3 M -> 6.6 M weights
train:
  epochs: 8
  batch_size: 32                    # more samples/s on a CPU than the paper's 8
  lr: 0.0003
  lr_step: 5
  num_workers: 0
  seeds: [0, 1, 2]                  # Table II's spread from three runs; paper: five
  # the suite's additions to Section V-B (pco.train):
  dropout: 0.2
  reverse_aug: true
  mirror_aug: true
  val_fraction: 0.1
  standardize: true
recipes:
  two_stream:
    reverse_aug: false
