# Part-aware VQ-VAE sized for this 2-core CPU: the run in docs/RESULTS.md (8000 steps of batch 64 on 64-frame
# windows, `ego4o dataset build --window 64 --stride 8`; 31 min with 1 thread beside a second training job).
# Same architecture as vqvae-paper.yaml with narrower convolutions and smaller codebooks. Train with
# --threads 1 on a busy machine: 2 threads that spin-wait on 2 shared cores ran 12x slower
# (docs/PERFORMANCE.md).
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
latent_window_norm: false        # measured: the code release's window norm cost 13 mm at 600 steps (docs/RESULTS.md)
ema_decay: 0.99
commit_beta: 1.0
train:
  lr: 5.0e-4
  batch: 64                     # 64-frame windows (dataset built with --window 64)
  steps: 8000
  joint_loss_weight: 40.0       # x MSE (m^2) of root-relative joints through recover_from_ric; measured best of 0/10/40
  seed: 1234
  checkpoint_every: 1000
  log_every: 25
  val_every: 1000
  val_max_windows: 1024
  threads: 1
