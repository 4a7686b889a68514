# Study 3, interaction topology (spec section 8): every robot forced exploring (correlated random
# walk for ever, no commitment); 100 runs of 1200 s. The neighbourhood sizes of a swarm without
# populations, the reference of topology.yaml's heat maps (topology_exploring.png).
name: study3_topology_exploring
scenario: ../../scenarios/study3/topology.yaml
seed: 1
replications: 100
set:
  controller.params.force: exploring
quick: {replications: 1, duration_s: 300}
