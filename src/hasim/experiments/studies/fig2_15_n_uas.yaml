# Thesis Fig. 2.15 (2.4.2): more UAS in the crowded 2D airspace (SAA1). Thesis: trajectory
# deviations, UAS flight times and separation violations all increase with the number of UAS;
# no mode/phase change. Counts: ours (the thesis's figure with the values is missing).
name: fig2_15_n_uas
title: "Number of UAS in the crowded airspace, SAA1 (Fig. 2.15)"
figure: n_uas
thesis_figure: "2.15"
scenario:
  base: crowded_2d
  n_manned: 180
fixed:
  saa: saa1
  responsibility: shared
  level_shares: [0.1, 0.6, 0.3]
axes:
  n_uas: [1, 2, 3, 4, 5]
# repetitions: the cap. Looks at 10, 20, ... repetitions: the study stops adding
# repetitions when every finding is decided or none could be by the cap (hasim.experiments.evaluation).
repetitions: 40
adaptive: {first: 10, step: 10, alpha: 0.05, spending: pocock}
episodes_per_repetition: 1
episodes_per_chunk: 1
root_seed: 215
quick:
  repetitions: 12
  adaptive: {first: 6, step: 6}
  axes:
    n_uas: [1, 3, 5]
