# Thesis Fig. 2.11 (2.4.2): sensitivity of the pilot model to r = (w1+w2+w3)/(w4+w5+w6), the
# ratio of the safety to the performance weights of the 2D reward, at several traffic
# densities of the crowded airspace (180 manned + 1 UAS at full density).
# Thesis: as r grows, manned and UAS trajectory deviations grow at every density; violations
# first fall, then rise again (pilots over-react).
# r is applied by flying policies trained at that r: {2d_level1_r10, ...}.npz in
# pilots.policy_dir or the shipped policies; without them every cell flies the same shipped
# policy and the report says the axis was not applied. r values: docs/algorithms.md §6.3 [REC].
name: fig2_11_reward_ratio
title: "Sensitivity to the reward-weight ratio r at several traffic densities (Fig. 2.11)"
figure: reward_ratio
thesis_figure: "2.11"
scenario:
  base: crowded_2d
  n_manned: 180
fixed:
  saa: saa1
  responsibility: shared
  level_shares: [0.1, 0.6, 0.3]
axes:
  reward_ratio: [1, 3, 10, 30, 100]
  n_manned: [60, 120, 180]
# repetitions: the cap. Looks at 10, 20, ... repetitions: the study stops adding
# repetitions when every finding is decided or none could be by the cap (hasim.experiments.evaluation).
repetitions: 40
adaptive: {first: 10, step: 10, alpha: 0.05, spending: pocock}
episodes_per_repetition: 1
episodes_per_chunk: 1
root_seed: 211
# mechanism check: manned deviation of aircraft that had an intruder within their 5 nm
# observation ring (the pilots' outer ring) vs those that never did
engagement_radius_nm: 5
quick:
  repetitions: 10
  adaptive: {first: 6, step: 4}
  axes:
    reward_ratio: [1, 10, 100]
    n_manned: [60, 180]
