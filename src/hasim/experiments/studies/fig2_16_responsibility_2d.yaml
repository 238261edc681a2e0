# Thesis Fig. 2.16 (2.4.2): separation responsibility in the crowded 2D airspace, SAA1 and
# SAA2: manned aircraft responsible (SAA off, level-1/2 pilots act), UAS responsible (pilots
# hold course, SAA on), shared (both act). Thesis: manned deviate more under shared than
# manned-only; UAS deviates more when responsible than when shared (SAA1); UAS flight time is
# shortest when manned are responsible; safest when the UAS is responsible.
name: fig2_16_responsibility_2d
title: "Separation responsibility, 2D (Fig. 2.16)"
figure: responsibility
thesis_figure: "2.16"
scenario:
  base: crowded_2d
  n_manned: 180
fixed:
  level_shares: [0.1, 0.6, 0.3]
axes:
  saa: [saa1, saa2]
  responsibility: [manned, uas, shared]
# repetitions: the cap. Looks at 10, 20, ... repetitions: the study stops adding
# repetitions when every finding is decided or none could be by the cap (hasim.experiments.evaluation).
repetitions: 40
adaptive: {first: 10, step: 10, alpha: 0.05, spending: pocock}
episodes_per_repetition: 1
episodes_per_chunk: 1
root_seed: 216
quick:
  repetitions: 16
  adaptive: {first: 8, step: 8}
