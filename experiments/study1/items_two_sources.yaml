# Study 1, items, two sources (spec/behaviours.md section 6): sources of items at 5 m
# (sources[0]) and 8 m (sources[1]), each replenished at 0.1 or 1.0 items/s: all four
# distance x rate combinations. The spec gives no trial count: 100 trials per configuration.
# Mechanisms: HS, RS, and Weighted Average with both confidence rules of spec 3.5, side by side
# (WA: the spec's (c_j + c_i) / 2, the default; WA-sum: c_j + c_i).
name: items_two_sources
scenario: ../../scenarios/study1/items_two_sources.yaml
seed: 1
replications: 100
grid:
  sources[0].rate_per_s: [0.1, 1.0]
  sources[1].rate_per_s: [0.1, 1.0]
  $mechanism:
    hs: {controller.params.aggregation: hs}
    rs: {controller.params.aggregation: rs}
    wa: {controller.params.aggregation: wa, controller.params.wa_confidence: mean}
    wa-sum: {controller.params.aggregation: wa, controller.params.wa_confidence: sum}
quick: {replications: 2, duration_s: 60}
