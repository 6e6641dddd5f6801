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
