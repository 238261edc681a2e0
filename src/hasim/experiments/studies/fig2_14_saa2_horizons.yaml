# Thesis Fig. 2.14 (2.4.2): SAA2 time horizon x distance horizon (scan radius) in the crowded
# 2D airspace. Thesis: the time horizon matters less than with SAA1; a larger distance
# horizon consistently improves safety; SAA2 deviates less but violates more than SAA1.
# SAA2 in both readings (docs/algorithms.md §4.3): geometric (aiming point, UAS speed kept) and
# literal (the thesis formula in knots and nm). 5 nm scan radius: a marked extreme, as in
# Fig. 2.13.
name: fig2_14_saa2_horizons
title: "SAA2: time and distance horizons (Fig. 2.14)"
figure: saa_horizons
thesis_figure: "2.14"
scenario:
  base: crowded_2d
  n_manned: 180
fixed:
  saa: saa2
  responsibility: shared
  level_shares: [0.1, 0.6, 0.3]
axes:
  saa2_mode: [geometric, literal]
  time_horizon_s: [20, 40, 60, 90, 120]
  scan_radius_nm: [5, 7.5, 10, 15, 20]
extremes:
  scan_radius_nm: [5]
# repetitions: the cap. Looks at 10, 20, ... repetitions: the study stops adding
# repetitions when every finding is decided or none could be by the cap (hasim.experiments.evaluation).
repetitions: 20
adaptive: {first: 10, step: 10, alpha: 0.05, spending: pocock}
episodes_per_repetition: 1
episodes_per_chunk: 1
root_seed: 213
quick:
  repetitions: 10
  adaptive: {first: 6, step: 4}
  axes:
    time_horizon_s: [20, 120]
    scan_radius_nm: [7.5, 20]
# SAA2 in its geometric reading (docs/algorithms.md §4.3); set fixed.saa2_mode: literal for the other.
# root_seed equals Fig. 2.13's on purpose: SAA1 and SAA2 fly identical traffic, compared pairwise.
