# Study 1, density (spec/behaviours.md section 6): one painted source at a distance drawn in
# [3, 8] m, 2 to 40 robots per metre of path (N = density x distance, 6 to 320 robots), the
# mechanisms HS, RS, WA and PI, 100 trials per density and mechanism with the same seeds across
# mechanisms. Measures: round trips per unit time, error of the nest estimate.
# Run: swarm experiment experiments/study1/density.yaml --out runs/density && swarm plot runs/density
# Mechanisms: HS, RS, PI and Weighted Average with both confidence rules of spec 3.5, side by side
# (WA: the spec's (c_j + c_i) / 2, the default; WA-sum: c_j + c_i).
name: density
scenario: ../../scenarios/study1/density.yaml
seed: 1
replications: 100
grid:
  $density_per_m: [2, 4, 6, 8, 10, 15, 20, 25, 30, 35, 40]
  $mechanism:
    hs: {controller.params.aggregation: hs}
    rs: {controller.params.aggregation: rs}
    wa: {controller.params.aggregation: wa, controller.params.wa_confidence: mean}
    wa-sum: {controller.params.aggregation: wa, controller.params.wa_confidence: sum}
    pi: {controller.params.aggregation: pi}
draw:
  # Drawn per trial from its seed: trial k has the same distance for every density and mechanism.
  sources[0].distance_m: {uniform: [3, 8], decimals: 2}
derive:
  robots.count: round($density_per_m * sources[0].distance_m)
quick: {replications: 2, duration_s: 60}
