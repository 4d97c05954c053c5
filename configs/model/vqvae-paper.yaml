# Part-aware VQ-VAE, the paper's sizes (seed §6.1; ego4o-code.md §1). Every key of VqvaeConfig is listed.
name: paper
mode: part                      # part | holistic
feature_dim: 263                # HumanML3D features (humanml3d.md §5)
part_dims: [7, 60, 48, 48, 50, 50]  # root, head+spine, left arm, right arm, left leg, right leg (checked)
width: 512                      # conv channels of the 6 encoders and the decoder
code_dim: 64                    # d per part; the decoder reads 6 x 64 = 384 channels
codebook_size: 4096             # codes per part
down_t: 2                       # two stride-2 blocks: one code per 4 frames
depth: 3                        # residual blocks per Resnet1D
dilation_growth: 3              # dilations 9, 3, 1
latent_window_norm: true        # unit Frobenius norm per part latent over the d x T' window
ema_decay: 0.99                 # codebook EMA
commit_beta: 1.0                # the code's weight on the summed commitment losses
train:
  lr: 1.0e-4                    # Adam (seed §6.1.2)
  lr_schedule: constant         # constant | cosine (to lr_min over the run)
  lr_min: 0.0
  batch: 128
  steps: 28000                  # ~30 epochs of Nymeria at batch 128 (ego4o-code.md §1 estimate)
  joint_loss_weight: 0.0        # the code trains on feature MSE only
  seed: 1234
  checkpoint_every: 1000
  log_every: 50
  val_every: 0                  # 0 = once per epoch
  val_max_windows: 0            # 0 = every validation window
  threads: 2
