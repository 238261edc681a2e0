# Thesis Fig. 2.13 (2.4.2): SAA1 time horizon x distance horizon (scan radius) in the crowded
# 2D airspace. Thesis: larger horizons -> more UAS deviation and flight time, less manned
# deviation, generally fewer violations up to a point. Sweep values: docs/algorithms.md §7 [REC].
# A 5 nm scan radius equals the separation R: the SAA cannot see an intruder before
# separation is lost. It is swept as a marked extreme (drawn, left out of the findings).
name: fig2_13_saa1_horizons
title: "SAA1: time and distance horizons (Fig. 2.13)"
figure: saa_horizons
thesis_figure: "2.13"
scenario:
  base: crowded_2d
  n_manned: 180
fixed:
  saa: saa1
  responsibility: shared
  level_shares: [0.1, 0.6, 0.3]
axes:
  time_horizon_s: [20, 40, 60, 90, 120]
  scan_radius_nm: [5, 7.5, 10, 15, 20]
extremes:
  scan_radius_nm: [5]
# repetitions: the cap. Looks at 10, 20, ... repetitions: the study stops adding
# repetitions when every finding is decided or none could be by the cap (hasim.experiments.evaluation).
repetitions: 40
adaptive: {first: 10, step: 10, alpha: 0.05, spending: pocock}
episodes_per_repetition: 1
episodes_per_chunk: 1
root_seed: 213
quick:
  repetitions: 10
  adaptive: {first: 6, step: 4}
  axes:
    time_horizon_s: [20, 60, 120]
    scan_radius_nm: [7.5, 10, 20]
