# The shipped model (models/cmu-neutral-300.dcm): every CMU clip in ../shared/mocap (or
# $DECOUPLE_DATA_DIR). Body mechanics from the neutral ones: the 44 BVH conversions and the 18
# neutral ASF/AMC trials that have no BVH conversion; the autoencoder from all 93 (the 22
# expressive conversions and 9 expressive AMC trials too). The paper's training otherwise:
# 60 Hz for the neutral set, 30 Hz for the unlabeled one, scaled conjugate gradient, a 70/30 split
# by clip. No Bandai clip: their licence (CC BY-NC 4.0) keeps them out of a shipped model.
# experiments/pretrained/run.sh trains it, exports it and writes results.md.
data:
  root: ${DECOUPLE_DATA_DIR:-../../../shared/mocap}
  cache_dir: runs/cache
  split: {test_fraction: 0.3, by: clip, seed: 1}
  neutral:
    frame_rate: 60
    amc_frame_rate: 120
    clips:
      - neutral/*.bvh
      - asf-amc/07/07_07.amc
      - asf-amc/07/07_09.amc
      - asf-amc/07/07_10.amc
      - asf-amc/08/08_03.amc
      - asf-amc/08/08_06.amc
      - asf-amc/08/08_08.amc
      - asf-amc/13/13_19.amc
      - asf-amc/13/13_32.amc
      - asf-amc/16/16_04.amc
      - asf-amc/16/16_12.amc
      - asf-amc/16/16_14.amc
      - asf-amc/16/16_18.amc
      - asf-amc/16/16_38.amc
      - asf-amc/16/16_42.amc
      - asf-amc/32/32_01.amc
      - asf-amc/32/32_02.amc
      - asf-amc/49/49_04.amc
      - asf-amc/49/49_05.amc
  unlabeled:
    frame_rate: 30
    amc_frame_rate: 120
    clips:
      - neutral/*.bvh
      - expressive/*.bvh
      - asf-amc/07/07_07.amc
      - asf-amc/07/07_09.amc
      - asf-amc/07/07_10.amc
      - asf-amc/08/08_03.amc
      - asf-amc/08/08_06.amc
      - asf-amc/08/08_08.amc
      - asf-amc/13/13_19.amc
      - asf-amc/13/13_32.amc
      - asf-amc/16/16_04.amc
      - asf-amc/16/16_12.amc
      - asf-amc/16/16_14.amc
      - asf-amc/16/16_18.amc
      - asf-amc/16/16_38.amc
      - asf-amc/16/16_42.amc
      - asf-amc/32/32_01.amc
      - asf-amc/32/32_02.amc
      - asf-amc/49/49_04.amc
      - asf-amc/49/49_05.amc
      - asf-amc/05/05_05.amc
      - asf-amc/05/05_06.amc
      - asf-amc/05/05_08.amc
      - asf-amc/05/05_16.amc
      - asf-amc/05/05_17.amc
      - asf-amc/05/05_18.amc
      - asf-amc/49/49_11.amc
      - asf-amc/49/49_13.amc
      - asf-amc/49/49_16.amc
features:
  heading_frame: true
network:
  hidden: 300
  correlation_hidden: 300
  corruption: {kind: mask, level: 0.1}
stages:
  autoencoder: {optimizer: scg, epochs: 1000, patience: 6, validation_fraction: 0.15}
  correlation: {optimizer: scg, epochs: 1000, patience: 6, validation_fraction: 0.15}
  finetune: {optimizer: scg, epochs: 1000, patience: 6, validation_fraction: 0.15}
run:
  seed: 1
  threads: 2
  output: runs/train
  name: pretrained
