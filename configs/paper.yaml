# The paper's setting on the real CMU clips in ../shared/mocap (or $DECOUPLE_DATA_DIR): neutral clips
# at 60 Hz for the correlation network and fine-tuning, all clips at 30 Hz for the autoencoder,
# a 70/30 split. Every key is documented in configs/README.md.
data:
  root: ${DECOUPLE_DATA_DIR:-../../shared/mocap}
  cache_dir: runs/cache
  split: {test_fraction: 0.3, by: clip, seed: 1}
  neutral:
    clips: [neutral/*.bvh]
    frame_rate: 60
    trim_tpose: auto
  unlabeled:
    clips: [neutral/*.bvh, expressive/*.bvh]
    frame_rate: 30
    trim_tpose: auto
features:
  heading_frame: true
network:
  hidden: 300              # the benchmark set is 300 / 150 / 50 / 15
  correlation_hidden: 300
  corruption: {kind: mask, level: 0.1}
stages:                    # full-batch scaled conjugate gradient, as MATLAB's trainscg in the paper
  autoencoder: {optimizer: scg, epochs: 1000, patience: 6, validation_fraction: 0.15}
  correlation: {optimizer: scg, epochs: 1000, patience: 6, validation_fraction: 0.15}
  finetune: {optimizer: scg, epochs: 1000, patience: 6, validation_fraction: 0.15}
run:
  seed: 1
  threads: 2
  output: runs/train
  name: paper
