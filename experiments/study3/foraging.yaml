# Study 3, foraging alone (spec section 8): strong (P_sigma = 0.7) and weak (0.1)
# cross-inhibition, P_rho = 0.7; 100 runs each. Figure: the runs over (share committed to A,
# share committed to B) at several times, with the histogram of runs (foraging_allocation.png).
name: study3_foraging
scenario: ../../scenarios/study3/foraging.yaml
seed: 1
replications: 100
grid:
  controller.params.p_inhibit: [0.7, 0.1]
quick: {replications: 2, duration_s: 600}
