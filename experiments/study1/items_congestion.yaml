# Study 1, items, congestion (spec/behaviours.md section 6): one source of items at 6.5 m with
# infinite quality (a grabbed item is replaced at once, so only congestion limits the swarm),
# 5 to 23 robots per metre of path (N = density x 6.5 m). The spec gives no trial count for the
# item experiments: 50 trials per density and mechanism.
# Mechanisms: HS, RS, and Weighted Average with both confidence rules of spec 3.5, side by side
# (WA: the spec's (c_j + c_i) / 2, the default; WA-sum: c_j + c_i).
name: items_congestion
scenario: ../../scenarios/study1/items_congestion.yaml
seed: 1
replications: 50
set:
  sources[0].distance_m: 6.5
grid:
  $density_per_m: [5, 8, 11, 14, 17, 20, 23]
  $mechanism:
    hs: {controller.params.aggregation: hs}
    rs: {controller.params.aggregation: rs}
    wa: {controller.params.aggregation: wa, controller.params.wa_confidence: mean}
    wa-sum: {controller.params.aggregation: wa, controller.params.wa_confidence: sum}
derive:
  robots.count: round($density_per_m * sources[0].distance_m)
quick: {replications: 2, duration_s: 60}
