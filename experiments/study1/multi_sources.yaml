# Study 1, several sources (spec/behaviours.md section 6): M = 3..6 sources around the nest,
# pi/M apart; SSS (all short), SLL (one short, the rest long), LLL (all long); 250 trials per
# condition, M and mechanism. Measure: the share of robots on each path, ranked.
# Mechanisms: HS, RS, and Weighted Average with both confidence rules of spec 3.5, side by side
# (WA: the spec's (c_j + c_i) / 2, the default; WA-sum: c_j + c_i).
name: multi_sources
seed: 1
replications: 250
conditions:
  - {name: SSS, scenario: ../../scenarios/study1/multi_sources_SSS.yaml}
  - {name: SLL, scenario: ../../scenarios/study1/multi_sources_SLL.yaml}
  - {name: LLL, scenario: ../../scenarios/study1/multi_sources_LLL.yaml}
grid:
  sources_count: [3, 4, 5, 6]
  $mechanism:
    hs: {controller.params.aggregation: hs}
    rs: {controller.params.aggregation: rs}
    wa: {controller.params.aggregation: wa, controller.params.wa_confidence: mean}
    wa-sum: {controller.params.aggregation: wa, controller.params.wa_confidence: sum}
quick: {replications: 2, duration_s: 60}
