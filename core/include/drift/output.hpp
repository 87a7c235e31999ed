// Plain-file outputs of a run: the output directory, particle CSVs, summary.json.
#pragma once

#include <string>

#include "drift/engine.hpp"

namespace drift {

/// Creates `dir` (and parents) and checks that a file can be written in it;
/// throws drift::Error (exit code 2) naming the directory otherwise.
void prepare_output_dir(const std::string& dir);

/// The file an output key names (output.initial_csv, output.final_csv): a relative name
/// under `out_dir`, an absolute one as given. Throws drift::Error (exit code 2) naming the
/// key when a relative name leaves `out_dir` (".."), names one of the run's own files or
/// folders (config.toml, summary.json, balance.csv, the H5Part, XDMF and PVTU outputs,
/// frames/, pvtu/, the checkpoint folder `checkpoint_dir`), names an existing folder, or
/// when an absolute name's folder does not exist or cannot be written. Does not write.
std::string output_path(const std::string& out_dir, const std::string& key, const std::string& name,
                        const std::string& checkpoint_dir = "checkpoints");

/// Writes `text` to `path` through a temporary file and a rename, so readers never see
/// a partial file; throws drift::Error (exit code 3) on failure.
void write_file_atomic(const std::string& path, const std::string& text);

/// Writes "id,x,y" rows, then one column per attribute (particles.attributes), with 17
/// significant digits (round-trip exact for float64).
void write_particles_csv(const std::string& path, const ParticleData& p);

/// Writes the load history as "step,t,max_over_min,max_over_mean,balanced,step_seconds,
/// balance_seconds,alive,released,removed" (max/min is inf while some rank is empty).
void write_load_csv(const std::string& path, const std::vector<LoadRecord>& history);

/// The particle-steps of the steps after `first_step` in a load history: each record's
/// particles in the run times the steps to the next record (N x steps while N is fixed).
double particle_steps(const std::vector<LoadRecord>& history, std::int64_t first_step);

/// The run summary as JSON (collective: phase times are reduced over the ranks;
/// the result is meaningful on rank 0). `wall_seconds` is the stepping time of the steps
/// from `first_step` (a restart's step, else 0) to the engine's step.
std::string summary_json(const Engine& engine, double wall_seconds, double setup_seconds,
                         std::int64_t first_step = 0);

}  // namespace drift
