# quick (default): a laptop CPU. Sizes chosen for a 2-core CPU: the exact FlowNetS encoder
# dominates DeepPCO: 48-83 samples/s at 16x512 on 2 cores in bfloat16 (train.amp on a CPU
# with AMX; float32 ~50), 90-150 s an epoch (measured over 8 epochs).
name: quick
data:
  sequences: ["00", "01", "02", "03", "04", "05", "06", "07", "08", "09", "10"]
  frames: 200                       # per synthetic sequence
sensor:
  azimuth_steps: 1024               # ~50k returns: two per pixel of a 16x512 image, 2x less disk
encoding:
  height: 16                        # learned as well as 32x448 at 3.5x the speed (prototype)
  width: 512                        # 0.7 deg columns: translation t_rel on 04 0.139 m vs 0.178
                                    # at 256 (Translation Sub-Network alone, 8 epochs, measured)
  pointnet_points: 1024
  grid_size: [32, 32, 8]
  grid_points: 4
train:
  epochs: 8                         # x4 data per epoch (reversed, mirrored): ~1,600 steps
  batch_size: 32                    # more samples/s on a CPU than the paper's 8
  lr: 0.0003                        # 4x the paper's batch, ~3x its rate (5e-4 diverged FlowNetS)
  lr_step: 5                        # halved once, for the last 3 epochs
  num_workers: 0
  seeds: [0, 1]                     # Tables II/III: two seeds show the spread; paper: five
