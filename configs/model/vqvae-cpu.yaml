# Part-aware VQ-VAE sized to train on a 2-core CPU in well under an hour on ~25k windows of 148 frames.
# Same architecture as vqvae-paper.yaml; narrower convs and smaller codebooks.
name: cpu
mode: part
feature_dim: 263
part_dims: [7, 60, 48, 48, 50, 50]
width: 128
code_dim: 32                    # the decoder reads 6 x 32 = 192 channels
codebook_size: 512
down_t: 2
depth: 3
dilation_growth: 3
latent_window_norm: true
ema_decay: 0.99
commit_beta: 1.0
train:
  lr: 5.0e-4                    # above the paper's 1e-4 for a short run (a 125-step probe: 1e-3 beat 3e-4)
  batch: 64
  steps: 3000
  joint_loss_weight: 0.0
  seed: 1234
  checkpoint_every: 500
  log_every: 25
  val_every: 500
  val_max_windows: 1024
  threads: 2
