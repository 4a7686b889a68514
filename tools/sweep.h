#pragma once
// Sweeps beyond one machine: the deterministic chunks of an expanded experiment (`swarm
// experiment ... --only K/N`), the Slurm job-array script and GNU parallel job file whose tasks
// run them (`--emit slurm|parallel`), and the merge of every chunk's run directories into the
// results.csv a local sweep writes (`swarm experiment DIR --merge`). Guide: docs/cluster.md.

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "experiment.h"

namespace swarm {

/// Indices into `plan` (run-id order) that `only` selects: "K/N" is chunk K (0-based) of N, the
/// runs i with i mod N == K; otherwise a comma-separated list of run ids. Throws BadInput on a
/// bad spec.
std::vector<std::size_t> select_runs(const ExperimentPlan& plan, const std::string& only);

/// Number of chunks to emit for `runs` runs: `chunks`, or ceil(runs / `chunk_size`), capped at
/// `runs`; by default chunks of 10 runs (at most 1000 chunks) for "slurm", one run each for
/// "parallel".
int chunk_count(std::size_t runs, const std::string& scheduler, std::optional<int> chunks,
                std::optional<int> chunk_size);

/// Writes the job file of `--emit` (DIR/slurm_array.sh or DIR/parallel_jobs.txt) and
/// DIR/emit.json, prints how to submit, resume and merge; returns the exit code (0).
int emit_jobs(const ExperimentOptions& options, const Experiment& experiment, std::size_t runs,
              std::size_t complete);

/// `swarm experiment DIR --merge`: results.csv of every run in DIR/experiment.json, as a local
/// sweep writes it; lists failed and missing runs (and the chunks to resubmit). Returns 0 when
/// every run is complete, 1 otherwise (results.csv is written either way).
int merge_experiment(const std::string& dir);

}  // namespace swarm
