# Study 1, the Leave Home ablations of spec/behaviours.md section 3.5: condition SL (short
# source 5 m, long 8 m) with the angle between the sources drawn in [pi/3, pi] as in
# two_sources.yaml, and with the long source fixed at 60 deg and at 180 deg from the short one;
# HS, RS and Weighted Average with both confidence rules (WA: the spec's (c_j + c_i) / 2, WA-sum:
# c_j + c_i) x the default Leave Home and its two variants (nest_exit: toward_next,
# nest_aggregation: once_per_visit). 20 trials per cell, the same seeds in every cell.
# Measures: committed robots per source over time, round trips, switches, nest error.
# Results: docs/social_odometry.md, section 9.
# Run: swarm experiment experiments/study1/ablations.yaml --out runs/ablations && swarm plot runs/ablations
name: ablations
seed: 1
replications: 20
conditions:
  - {name: SL, scenario: ../../scenarios/study1/two_sources_SL.yaml}
  - name: SL-60
    scenario: ../../scenarios/study1/two_sources_SL.yaml
    set:
      sources[1].angle_rad: 1.0471975511965976
  - name: SL-180
    scenario: ../../scenarios/study1/two_sources_SL.yaml
    set:
      sources[1].angle_rad: 3.141592653589793
grid:
  $variant:
    default: {}
    toward_next: {controller.params.nest_exit: toward_next}
    once_per_visit: {controller.params.nest_aggregation: once_per_visit}
  $mechanism:
    hs: {controller.params.aggregation: hs}
    rs: {controller.params.aggregation: rs}
    wa: {controller.params.aggregation: wa, controller.params.wa_confidence: mean}
    wa-sum: {controller.params.aggregation: wa, controller.params.wa_confidence: sum}
quick: {replications: 2, duration_s: 60}
