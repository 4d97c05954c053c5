# ego4o VQ-VAE configuration (written by save_vqvae_config; every key is listed)
name: cpu
mode: part
feature_dim: 263
part_dims: [7, 60, 48, 48, 50, 50]
width: 64
code_dim: 32
codebook_size: 256
down_t: 2
depth: 3
dilation_growth: 3
latent_window_norm: false
ema_decay: 0.98999999999999999
commit_beta: 1
train:
  lr: 0.00050000000000000001
  lr_schedule: cosine
  lr_min: 0
  batch: 64
  steps: 4000
  joint_loss_weight: 40
  seed: 1234
  checkpoint_every: 1000
  log_every: 25
  val_every: 500
  val_max_windows: 1024
  threads: 1
