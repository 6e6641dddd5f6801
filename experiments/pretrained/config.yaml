# The shipped model (models/cmu-neutral-300.dcm): every CMU person in ../shared/mocap (or
# $DECOUPLE_DATA_DIR), in CMU's own ASF/AMC trials (11 people; the BVH files in neutral/ and
# expressive/ are conversions of 66 of them). Body mechanics from the 92 neutral trials, the
# autoencoder from all 123; each trial also as its mirror image. The recipe that
# experiments/generalisation chose on subject-wise folds (decouple-train cv on these people and
# HDM05's): early stopping judged on people the stage does not train on (validation_by: subject)
# and mirrored clips; the paper's training otherwise: 60 Hz for the neutral set, 30 Hz for the
# unlabeled one, scaled conjugate gradient, a 70/30 test split by clip. No Bandai clip (CC BY-NC
# 4.0) and no HDM05 clip (CC BY-SA 3.0 would pass to the model): CMU's terms only. The model's
# rest skeleton is the first clip's in file order (asf-amc/02/02_01.amc: subject 02).
# experiments/pretrained/run.sh trains it, exports it and writes results.md.
data:
  root: ${DECOUPLE_DATA_DIR:-../../../shared/mocap}
  cache_dir: runs/cache
  split: {test_fraction: 0.3, by: clip, seed: 1, validation_by: subject}
  neutral:
    frame_rate: 60
    amc_frame_rate: 120
    mirror: true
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
  unlabeled:
    frame_rate: 30
    amc_frame_rate: 120
    mirror: true
    clips:
      - asf-amc/*/*.amc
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
