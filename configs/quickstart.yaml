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
