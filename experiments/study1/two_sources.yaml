# Study 1, two sources (spec/behaviours.md section 6): a short (5 m) and a long (8 m) path,
# conditions SS, SL, LL, the angle between the sources drawn in [pi/3, pi] by the scenario from
# the seed; 1000 trials per condition and mechanism, the same seeds across mechanisms and
# conditions. Measures: robots committed to each source over time, round trips, switches.
# PI is left out: it knows one source only, so it makes no choice between two.
# Mechanisms: HS, RS, and Weighted Average with both confidence rules of spec 3.5, side by side
# (WA: the spec's (c_j + c_i) / 2, the default; WA-sum: c_j + c_i).
name: two_sources
seed: 1
replications: 1000
conditions:
  - {name: SS, scenario: ../../scenarios/study1/two_sources_SS.yaml}
  - {name: SL, scenario: ../../scenarios/study1/two_sources_SL.yaml}
  - {name: LL, scenario: ../../scenarios/study1/two_sources_LL.yaml}
grid:
  $mechanism:
    hs: {controller.params.aggregation: hs}
    rs: {controller.params.aggregation: rs}
    wa: {controller.params.aggregation: wa, controller.params.wa_confidence: mean}
    wa-sum: {controller.params.aggregation: wa, controller.params.wa_confidence: sum}
quick: {replications: 2, duration_s: 60}
