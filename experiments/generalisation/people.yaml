# Every person in ../shared/mocap on CMU's ASF/AMC skeleton, for subject-wise cross-validation
# (decouple-train cv): CMU's 123 ASF/AMC trials (11 people, subject 69 among them; the BVH files in
# neutral/ and expressive/ are conversions of 66 of these trials, so they are left out rather than
# counted twice) and HDM05's three actors (HDM_bd, HDM_bk, HDM_dg: jogs, each with its own ASF).
# Otherwise the paper's recipe: the study's baseline, each lever of run.sh set on top of it (the
# shipped model, experiments/pretrained/config.yaml, is this with mirroring, on CMU's people
# only). decouple-train cv splits by subject, so early stopping is judged on held-out people.
# HDM05 is CC BY-SA 3.0: a model trained on it and shipped must say so (../shared/mocap/SOURCES.md
# section 5).
data:
  root: ${DECOUPLE_DATA_DIR:-../../../shared/mocap}
  cache_dir: runs/cache
  split: {test_fraction: 0.3, by: subject, seed: 1}
  neutral:
    frame_rate: 60
    amc_frame_rate: 120
    clips:
      - asf-amc/02/02_0[1-3].amc
      - asf-amc/05/05_01.amc
      - asf-amc/06/06_01.amc
      - asf-amc/07/*.amc
      - asf-amc/08/*.amc
      - asf-amc/09/*.amc
      - asf-amc/13/*.amc
      - asf-amc/16/*.amc
      - asf-amc/32/*.amc
      - asf-amc/49/49_0[1-5].amc
      - asf-amc/69/*.amc
      - hdm05/*/*.amc
  unlabeled:
    frame_rate: 30
    amc_frame_rate: 120
    clips:
      - asf-amc/*/*.amc
      - hdm05/*/*.amc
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
  output: runs/generalisation
  name: people
