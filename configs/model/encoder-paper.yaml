# Multi-modal encoder, the paper's sizes (seed §6.2; ego4o-code.md §2). Every key of EncoderConfig is listed.
# Trains against a part VQ-VAE (configs/model/vqvae-paper.yaml: K = 4096 codes per part, 64 dims).
name: paper
d_model: 512                    # IMU/text/image token width and the first stack
heads: 4
layers1: 4                      # post-LN, ReLU (libtorch's TransformerEncoderLayer)
ffn1: 2048
width2: 256                     # Linear 512 -> 256, then the second stack (the code's choice; the paper is silent)
heads2: 4
layers2: 3
ffn2: 1024
dropout: 0.1                    # every layer, and after the positional encoding
text_dim: 512                   # CLIP ViT-B/32 pooled text feature (zeros until the text issue fills it)
image_dim: 512                  # CLIP ViT-B/32 image feature (zeros until the image issue fills it)
slot_embedding: false           # the code has no sensor-type embedding; true adds a learned vector per slot
max_token_steps: 64             # sinusoidal table: 2 + 6 x 64 positions (a window is 37 steps)
gumbel_tau: 1.0                 # hard Gumbel-softmax in training, straight-through into the frozen decoder
loss: code                      # code: CE + lambda x MSE(normalised features); paper: CE + lambda x joint error (mm)
lambda: 1.0                     # the released configs' recon_loss_weight (the paper's 0.001 goes with loss: paper)
recon_latents: gumbel           # gumbel: the reconstruction terms decode the hard Gumbel codes; expected: the softmax mixture
joint_loss_weight: 0.0          # x root-relative joint MSE (m^2) through the decoder; the paper has none
train:
  lr: 1.0e-4                    # Adam
  lr_schedule: constant         # constant | cosine (to lr_min over the run)
  lr_min: 0.0
  batch: 128
  epochs: 25                    # Nymeria: 25 epochs (ego4o-code.md §2)
  steps: 0                      # > 0 overrides epochs
  seed: 1234
  setups: train                 # uniform over the 24 setups + all five, per sample
  noisy_input: true             # imu_noisy when the dataset has it
  grad_clip: 0.0                # 0 = off
  weight_ema: 0.0               # decay of a moving average of the weights, kept from weight_ema_start and shipped; 0 = off
  weight_ema_start: 0
  checkpoint_every: 1000
  log_every: 50
  val_every: 0                  # 0 = once per epoch
  val_max_windows: 0            # 0 = all
  threads: 2
