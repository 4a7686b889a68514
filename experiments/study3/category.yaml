# Study 3, category game (spec section 8): r0 in {0.2, 0.3, 0.4} m x P_s in {0.0003, 0.0006,
# 0.001, 0.002}, P_sigma = 0; 100 runs per point, each until convergence or 12000 s. Figures:
# words and categories over time per r0 (category_over_time.png), convergence time, final
# category centre error and radius against P_s per r0 (category_vs_ps.png).
name: study3_category
scenario: ../../scenarios/study3/category.yaml
seed: 1
replications: 100
grid:
  controller.params.r0_m: [0.2, 0.3, 0.4]
  controller.params.p_speak: [0.0003, 0.0006, 0.001, 0.002]
quick: {replications: 2, duration_s: 600}
