# A second stage for vqvae-holistic-cpu.yaml: 4000 more steps warm-started from its 8000-step model
# (`ego4o train vqvae --init`), cosine-annealed from 5e-4 to 0, on a dataset with playback-speed copies
# (`dataset build --speeds 0.8,1,1.25`). Commands and numbers: docs/RESULTS.md. Same architecture as vqvae-holistic-cpu.yaml.
name: holistic-cpu
mode: holistic
feature_dim: 263
part_dims: [7, 60, 48, 48, 50, 50]
width: 64
code_dim: 192                   # the part model's total latent width, 6 x 32
codebook_size: 1536             # the part model's total codes, 6 x 256
down_t: 2
depth: 3
dilation_growth: 3
latent_window_norm: false        # measured: the code release's window norm cost 13 mm at 600 steps (docs/RESULTS.md)
ema_decay: 0.99
commit_beta: 1.0
train:
  lr: 5.0e-4
  lr_schedule: cosine
  lr_min: 0.0
  batch: 64                     # 64-frame windows (dataset built with --window 64)
  steps: 4000
  joint_loss_weight: 40.0       # x MSE (m^2) of root-relative joints through recover_from_ric; measured best of 0/10/40
  seed: 1234
  checkpoint_every: 1000
  log_every: 25
  val_every: 500
  val_max_windows: 1024
  threads: 1
