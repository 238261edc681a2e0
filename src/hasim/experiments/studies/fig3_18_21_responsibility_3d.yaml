# Thesis Figs. 3.18-3.21 (3.3.2): separation responsibility in the crowded 3D airspace from
# real traffic (188 manned + 3 UAS, 600 km x 300 km x 45,000 ft), SAA1 and SAA2, for several
# numbers of UAS; level-1/2 pilots use dynamic level-k. Safety metric: all separation
# violations (manned and unmanned). Thesis: manned deviate more when only they are responsible
# than when shared (3.18); UAS deviate more when responsible than when shared (3.19); UAS
# flight time shortest when manned are responsible (3.20); safest when shared (3.21).
name: fig3_18_21_responsibility_3d
title: "Separation responsibility, 3D, several numbers of UAS (Figs. 3.18-3.21)"
figure: responsibility
thesis_figure: "3.18-3.21"
scenario:
  base: airspace_3d
  source: switzerland
  duration_s: 3600
fixed:
  level_shares: [0.1, 0.6, 0.3]
  pilot_horizon_nm: 10
axes:
  saa: [saa1, saa2]
  responsibility: [manned, uas, shared]
  n_uas: [1, 3, 5]
# repetitions: the cap. Looks at 10, 20, ... repetitions: the study stops adding
# repetitions when every finding is decided or none could be by the cap (hasim.experiments.evaluation).
repetitions: 20
adaptive: {first: 10, step: 10, alpha: 0.05, spending: pocock}
episodes_per_repetition: 1
episodes_per_chunk: 1
root_seed: 318
quick:
  repetitions: 8
  adaptive: {first: 4, step: 4}
  axes:
    n_uas: [3]
