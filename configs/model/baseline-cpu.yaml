# The IMUPoser network (imu-synthesis.md §3) retrained on our data as the peer: IMUPoser's full sizes, the same
# data, subsets and budget (steps x batch) as configs/model/encoder-cpu.yaml, IMUPoser's learning rate.
name: imuposer-cpu
input_dim: 60                   # 5 sites x (acc/30 (3) + R_world_sensor row-major (9)); absent sites zeros
hidden: 192                     # IMUPoser has 512; 192 gives the same training FLOPs per step as encoder-cpu (~23 GFLOP at batch 16)
layers: 2
bidirectional: true
input_dropout: 0.2
joint_loss_weight: 40.0         # x MSE of root-relative joints (m), beside the MSE of normalised features; tuned: 40 beat 1 by 13 mm at 800 steps (docs/RESULTS.md)
train:
  lr: 3.0e-4                    # IMUPoser
  batch: 16
  epochs: 0
  steps: 6400
  seed: 1234
  setups: train
  noisy_input: true
  grad_clip: 0.0
  weight_ema: 0.999             # ship the weights' moving average from step 1600, not the last step (RESULTS.md)
  weight_ema_start: 1600
  checkpoint_every: 500
  log_every: 25
  val_every: 800
  val_max_windows: 0
  threads: 1                    # one thread: on this shared 2-core machine 2 threads ran 3-4x slower under load (spin-waiting threads)
