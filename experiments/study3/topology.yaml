# Study 3, interaction topology (spec section 8): populations locked, |P_A| = p robots on source
# A and N - p = 50 - p on B, for every p in 0..50; 100 runs per point, 1200 s each (the measure
# counts after the 200 s walk). The all-exploring case is topology_exploring.yaml (one point:
# force_split has no effect there, and a grid over it would repeat the same seeds). Figure:
# heat maps of the neighbourhood sizes within and between populations against p, with two
# cross-sections (topology_heatmaps.png).
name: study3_topology
scenario: ../../scenarios/study3/topology.yaml
seed: 1
replications: 100
set:
  controller.params.force: committed
grid:
  controller.params.force_split: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32, 33, 34, 35, 36, 37, 38, 39, 40, 41, 42, 43, 44, 45, 46, 47, 48, 49, 50]
quick: {replications: 1, duration_s: 300}
