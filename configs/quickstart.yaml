# Quickstart: the synthetic corpus, generated in memory (no files needed).
# Every key is documented in configs/README.md.
data:
  cache_dir: runs/cache
  split: {test_fraction: 0.3, by: clip, seed: 1}
  neutral:
    frame_rate: 60
    synthetic: {seed: 1, neutral: 40, expressive: 20, seconds: 10, fps: 60, actors: 8, take: neutral}
  unlabeled:
    frame_rate: 30
    synthetic: {seed: 1, neutral: 40, expressive: 20, seconds: 10, fps: 60, actors: 8, take: all}
features: {}
network:
  hidden: 300
  correlation_hidden: 300
  corruption: {kind: mask, level: 0.1}
stages:
  autoencoder: {optimizer: adam, learning_rate: 0.001, epochs: 40, batch_size: 128, patience: 6}
  correlation: {optimizer: adam, learning_rate: 0.001, epochs: 40, batch_size: 128, patience: 6}
  finetune: {optimizer: adam, learning_rate: 0.0003, epochs: 30, batch_size: 128, patience: 6}
run:
  seed: 1
  threads: 1  # one thread: two trainings at once then run side by side (2 threads: 1.17x faster alone, 6x slower each when two share 2 cores)
  output: runs/train
  name: quickstart
