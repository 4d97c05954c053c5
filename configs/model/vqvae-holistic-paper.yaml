# The "traditional" single-codebook VQ-VAE (seed §10) at the paper preset's budget: one encoder over all 263
# dims with the part model's total latent width (6 x 64 = 384 channels, so the same decoder) and its total
# number of codes (6 x 4096 = 24576 in one codebook).
name: holistic-paper
mode: holistic
feature_dim: 263
part_dims: [7, 60, 48, 48, 50, 50]
width: 512
code_dim: 384
codebook_size: 24576
down_t: 2
depth: 3
dilation_growth: 3
latent_window_norm: true
ema_decay: 0.99
commit_beta: 1.0
train:
  lr: 1.0e-4
  batch: 128
  steps: 28000
  joint_loss_weight: 0.0
  seed: 1234
  checkpoint_every: 1000
  log_every: 50
  val_every: 0
  val_max_windows: 0
  threads: 2
