# Multi-modal encoder sized to train on a 2-core CPU in under an hour (6400 steps, ~2-3 steps/s with 1 thread on the
# mixed 148- and 60-frame windows of `make model`), against configs/model/vqvae-cpu.yaml (K = 256 codes per part). Same architecture as encoder-paper.yaml: narrower, 2 + 2 layers.
name: cpu
d_model: 128
heads: 4
layers1: 2
ffn1: 512
width2: 128
heads2: 4
layers2: 2
ffn2: 512
dropout: 0.1
text_dim: 512
image_dim: 512
slot_embedding: false
max_token_steps: 64
gumbel_tau: 1.0
loss: code
lambda: 10.0                    # x feature MSE through the decoder; measured 1 / 10 and the paper's form (docs/RESULTS.md)
recon_latents: gumbel           # the paper's hard Gumbel; 'expected' measured level at 800 steps, worse with argmax
joint_loss_weight: 400.0        # x root-relative joint MSE (m^2), 40x the feature term's weight as in the baseline; measured (docs/RESULTS.md)
code_temperature: 1.25          # inference only: logits / 1.25 before expected decoding; calibrated by subject fold (docs/RESULTS.md)
train:
  lr: 3.0e-4                    # higher than the paper's 1e-4: a short run
  batch: 16
  epochs: 0
  steps: 6400                   # the budget; configs/model/baseline-cpu.yaml gets the same steps x batch
  seed: 1234
  setups: train
  noisy_input: true
  grad_clip: 0.0
  weight_ema: 0.999             # ship the weights' moving average from step 1600, not the last step (RESULTS.md)
  weight_ema_start: 1600
  checkpoint_every: 400
  log_every: 25
  val_every: 800
  val_max_windows: 0
  threads: 1                    # one thread: on this shared 2-core machine 2 threads ran 3-4x slower under load (spin-waiting threads)
