# Study 3, naming games (spec section 8): classic and spatial games x strong (P_sigma = 0.7) and
# weak (0.1) cross-inhibition x P_s in {0.0003, 0.0006, 0.001, 0.002}; 100 runs per point, each
# until convergence or 12000 s. Figures: outcome bars OO/OX/XO/XX per game and cross-inhibition
# (naming_outcomes.png), outcomes by P_X / (P_O + P_X) bin (naming_outcomes_by_px.png), the
# origin of the first word over time (naming_first_word.png), contact and movement rates
# (naming_contacts.png), convergence times (naming_convergence.png).
name: study3_naming
scenario: ../../scenarios/study3/naming.yaml
seed: 1
replications: 100
grid:
  controller.params.game: [classic, spatial]
  controller.params.p_inhibit: [0.7, 0.1]
  controller.params.p_speak: [0.0003, 0.0006, 0.001, 0.002]
quick: {replications: 2, duration_s: 600}
