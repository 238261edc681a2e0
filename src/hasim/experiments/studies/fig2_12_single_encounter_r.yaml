# Thesis Fig. 2.12 (2.4.2): the effect of r in single UAS-manned encounters without
# surrounding traffic: 5,000 encounter episodes per repetition, 1,000 repetitions per r value
# (the thesis; here capped at 40 so that the full reproduction runs within an hour).
# Thesis: violations decrease as r increases.
# Encounters: the 2.4.1 geometry (conflict detected 20 s before the 5 nm loss), random
# approach angle 45-180 deg, manned speed 150-550 kt, closest-approach offset within 2.5 nm;
# the manned pilot's level is drawn from the 10/60/30 % mix.
name: fig2_12_single_encounter_r
title: "Single encounters: violations vs the reward-weight ratio r (Fig. 2.12)"
figure: reward_ratio_single
thesis_figure: "2.12"
scenario:
  base: encounter_2d
  approach_angle_deg: [45, 180]
  manned_speed_kt: [150, 550]
  miss_max_nm: 2.5
fixed:
  saa: saa1
  responsibility: shared
  level_shares: [0.1, 0.6, 0.3]
axes:
  reward_ratio: [1, 3, 10, 30, 100]
# repetitions: the cap. Looks at 10, 20, ... repetitions: the study stops adding
# repetitions when every finding is decided or none could be by the cap (hasim.experiments.evaluation).
repetitions: 40
adaptive: {first: 10, step: 10, alpha: 0.05, spending: pocock}
episodes_per_repetition: 5000
episodes_per_chunk: 5000
root_seed: 212
quick:
  repetitions: 8
  adaptive: {first: 4, step: 4}
  episodes_per_repetition: 1000
  episodes_per_chunk: 1000
