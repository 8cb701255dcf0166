# quick (default): a laptop CPU; every table from one command (docs/speed.md: its minutes on 2 cores in float32).
# DeepPCO's shared recipe was checked against frame-skip pairs, no reversal, a cosine schedule,
# yaw rotations, fewer epochs and no mirroring on the held-out drives 08 and 09 (docs/recipe.md,
# "DeepPCO's recipe") and kept; its Translation Sub-Network's layers were chosen there too; on
# nine held-out drives (08, 09 and the synthetic world's 11-14, 16-18: docs/recipe.md, "Nine
# held-out drives") batch 16, 16x256 images and reversed pairs were kept (without them:
# 0.154 m against 0.107 at the same steps), no dropout, 120 m depth, frame skips inside the training speeds,
# unrounded depth, scaled worlds and k = 10 or 1000 in Eq. (6) were not; on the six drives of
# unseen styles (30-35, docs/recipe.md "Taking the street out of the speed") fourteen training
# drives at the same steps were kept (0.144 m against 0.168 there, level on the nine), and
# widened training speeds, drawn-style training drives, scaled worlds, frame skips and no head
# dropout were not;
# the baselines' per-model recipes below are kept on the held-out drives 08 and 09, all but
# PointGrid's, still provisional (docs/recipe.md, "The baselines' recipes").
name: quick
data:
  sequences: ["00", "01", "02", "03", "04", "05", "06", "07", "08", "09", "10",
              "22", "23", "24", "25", "27", "28", "29"]
  # KITTI's seven training styles (00-03, 05-07) twice: each fixed style's street again (22-25,
  # 27-29, id % 11), so that no one street's look tells a style's speed (docs/recipe.md)
  train: ["00", "01", "02", "03", "05", "06", "07", "22", "23", "24", "25", "27", "28", "29"]
  # held out whole from every training: they pick each run's best epoch and DeepPCO's
  # recipe, on streets and speeds no network has seen (08 slow, 09 fast; docs/recipe.md,
  # "Where a choice is judged"); the tails share the training drives' streets and cannot
  # see that
  val: ["08", "09"]
  # and seven more drives of the synthetic world in the training drives' styles (00-03,
  # 05-07; not the test drives', 15 and 21, nor 08's and 09's, 19 and 20), never trained on
  # nor chosen on: the report scores every run on all nine, whole (pco.studies.held_out)
  held_out: ["11", "12", "13", "14", "16", "17", "18"]
  # and six drives of styles no training drive has, each street and drive drawn at random
  # (pco.data.styles, ranges from KITTI's training drives): on them no look a network knows
  # tells the speed, so they show whether it measures the motion (docs/recipe.md)
  unseen: ["30", "31", "32", "33", "34", "35"]
  # once a reproduction has written everything, only the drives KISS-ICP and the notebooks read
  # (04, 10) keep their scans; the others keep their caches (pco.data.pruned)
  cache_only: true
  frames: 200                       # per synthetic sequence
sensor:
  azimuth_steps: 1024               # ~60k returns: four per pixel of a 16x256 image
encoding:
  height: 16
  # both checked on nine held-out drives, DeepPCO at batch 16 (docs/recipe.md, "The encoding")
  width: 256                        # 1.4 deg columns: t_rel 0.113 m over seeds 0-4, 512 columns
                                    # 0.117 (worse on all five) at 1.5-2x the time
  max_range: 40.0                   # m: 0.16 m per depth level; 120 m (0.47 m): 0.161 / 0.160
                                    # against 0.111 / 0.122, seeds 0 / 1
  pointnet_points: 512
  grid_size: [32, 32, 8]
  grid_points: 4
model:
  width: 0.25                       # every channel count / 4 (notebook 03 counts the weights)
  # the Translation Sub-Network on FlowNetS's six stride-2 layers: held-out 08/09 t_rel 0.110 /
  # 0.117 m (seeds 0 / 1), all ten 0.108 / 0.113 at 1.2x the step, the suite's six strided
  # convs 0.149 / 0.162, those at FlowNetS's widths 0.123 / 0.135 (docs/recipe.md, "DeepPCO's
  # recipe"; measured at 16x512); at quick's recipe on the nine drives the ten layers are worse
  # on every seed: 0.122 against 0.107 m, seeds 0-2
  translation: flownets_strided
train:
  # the baselines': 4 epochs of the fourteen drives are the optimizer steps of the 8 of seven
  # drives they were chosen at; the DeepPCO family's recipe below: 3
  epochs: 4
  batch_size: 32                    # more samples/s on a CPU than the paper's 8 (DeepPCO: 16, below)
  lr: 0.0003                        # 4x the paper's batch, 3x its rate (5e-4 diverged width-1 FlowNetS)
  lr_step: 3                        # halved once, for the last epoch
  num_workers: 0
  seeds: [0, 1, 2]                  # Table II's spread from three runs; paper: five
  # the suite's additions to Section V-B (pco.training.train):
  dropout: 0.2
  reverse_aug: true                 # held-out 08/09: 28 % below the constant guess; frame
  mirror_aug: true                  # skips 1 and 2 beside them: 26 % (docs/recipe.md)
  val_fraction: 0.1                 # sizes the stretch the curve scores after its pairs (epochs: 08/09)
  standardize: true
# Table II from the DeepPCO runs' heads, not three more trainings of each sub-network: the
# same training here (float32/bfloat16, no scaler), docs/tables.md
tables:
  subnetworks_alone: false
# per-model recipes, kept on the held-out drives 08/09, seeds 0 / 1 (docs/recipe.md, "The
# baselines' recipes"); PointGrid's is provisional
recipes:
  # the DeepPCO family at batch 16, twice the updates: nine held-out drives 0.117 m against
  # 0.127 at 32, ahead on all five seeds (paired t -4.27), 16x512; at 16x256 and batch 16 the
  # held-out rate 6e-4: 0.105 against 0.113 at 3e-4, ahead on all five (paired t -6.5); 6
  # epochs halved after 4: 0.107 against 0.105 at 8 epochs halved after 5 (seeds 0-2, paired t
  # 1.6: within their spread) for 0.7 of the time, which the budget needs (docs/recipe.md,
  # "DeepPCO's recipe on the nine held-out drives"); on the fourteen drives the same steps
  # are 3 epochs halved after 2
  deeppco:
    batch_size: 16
    lr: 0.0006
    epochs: 3
    lr_step: 2
  deeppco_single_branch:            # Table III: the same recipe as the two-branch model
    batch_size: 16
    lr: 0.0006
    epochs: 3
    lr_step: 2
  deeppco_augmented:                # notebook 08: DeepPCO's recipe with corruptions mixed in
    batch_size: 16
    lr: 0.0006
    epochs: 3
    lr_step: 2
  two_stream:
    reverse_aug: false              # held-out t_rel 0.170 m; with it 0.645, the zero prediction
  resnet18:
    reverse_aug: false              # held-out 0.163 m, with it 0.160: the same at half the time
  deepvo:
    reverse_aug: false              # held-out 0.203 m, with it 0.210: the same at half the time
  pointnet:                         # float32 (batch norm) at a quarter of DeepPCO's samples/s:
    reverse_aug: false              # one copy of each pair instead of four
    mirror_aug: false
    lr: 0.001                       # held-out t_rel 0.197 m, 3e-4: 0.218 (r_rel the other
                                    # way: cannot tell, kept)
  pointgrid:                        # float32 (3-D convs), as PointNet; not yet checked on 08/09
    reverse_aug: false
    mirror_aug: false
# beyond the paper (notebooks 07, 08), cut to the budget's 6 minutes: KISS-ICP is most of them
# (one core per run, two runs at a time, 1-30 frames/s in this world); the paper profile keeps
# more levels, whole drives and both test drives
prior:
  # every k-th scan up to the 8th: fixed before any result, so that on any drive slower than the
  # training drives' fastest step (2.4 m per frame) some skips ask for steps no training pair has
  skips: [1, 2, 3, 4, 5, 6, 8]
  scenario_frames: 170              # 115-190 m: at least one 100 m devkit segment each
robustness:
  # a study reported on a test drive, never a choice made there: the drive is fixed by the
  # devkit's need for whole 100 and 200 m segments in 150 scans, which only the longer test
  # drive meets (its length is ground truth the split already shows, not a result)
  sequences: ["04"]
  icp_frames: 150
  noise: [0.1, 0.3]                 # around the encoding's 0.16 m depth step
  dropout: [0.6, 0.9]
  beams: [32, 16]
  fog: [60.0, 30.0]
  motion: [1]
# the learning curve (python -m pco curve, notebook 09): DeepPCO on the first pairs of each of
# quick's own fourteen training drives, up to all of them (quick's own training), each run's
# epoch picked on 08 and 09, scored on the nine held-out drives and the six of unseen styles
curve:
  pairs: [175, 350, 700, 1393, 2786]
  seeds: [0, 1]
  steps: 2091                       # quick's own DeepPCO's: 3 epochs of 2,786 pairs x 4 at batch 16
  report: docs/results/curve        # committed
