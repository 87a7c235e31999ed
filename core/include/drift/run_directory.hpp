// The output directory of a run (--out): which of its files are drift's own, whether it
// holds an earlier run's outputs, and removing those (and nothing else) for --overwrite.
// docs/OUTPUT.md "The output directory".
#pragma once

#include <string>
#include <vector>

namespace drift {

/// The names a run writes directly under its output directory (files and folders). A
/// relative output.initial_csv or output.final_csv may not take one of them.
const std::vector<std::string>& run_output_names();

/// An earlier run's outputs in `dir`: the names of drift's own files and folders found
/// there, in the order of run_output_names(), plus the particle CSVs and the checkpoint
/// folder that the earlier run's config.toml names (when they lie inside `dir`).
/// Empty when `dir` does not exist or holds none of them.
std::vector<std::string> earlier_run_outputs(const std::string& dir);

/// The message for a fresh run into `dir` that holds `found` (exit code 2).
std::string earlier_run_message(const std::string& dir, const std::vector<std::string>& found);

/// Removes the earlier run's outputs from `dir`: drift's own files, the frames, PVTU
/// pieces and checkpoints inside its folders (the folders stay), and the CSVs the earlier
/// config.toml names inside `dir`. Files of other programs stay.
/// Throws drift::Error (exit code 3) naming a file that cannot be removed.
void remove_earlier_run(const std::string& dir);

}  // namespace drift
