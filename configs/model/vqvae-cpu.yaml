# Part-aware VQ-VAE sized for this 2-core CPU: the run in docs/RESULTS.md (2000 steps, about 23 min with
# 1 thread on a shared machine; 6 steps/s when the machine is otherwise idle). Same architecture as
# vqvae-paper.yaml with narrower convolutions and smaller codebooks. Train with --threads 1 on a busy
# machine: 2 OpenMP threads that spin-wait on 2 shared cores ran 10x slower (docs/PERFORMANCE.md).
name: cpu
mode: part
feature_dim: 263
part_dims: [7, 60, 48, 48, 50, 50]
width: 64
code_dim: 32                    # the decoder reads 6 x 32 = 192 channels
codebook_size: 256
down_t: 2
depth: 3
dilation_growth: 3
latent_window_norm: true
ema_decay: 0.99
commit_beta: 1.0
train:
  lr: 5.0e-4
  batch: 32
  steps: 2000
  joint_loss_weight: 0.0
  seed: 1234
  checkpoint_every: 500
  log_every: 25
  val_every: 250
  val_max_windows: 1024
  threads: 2
