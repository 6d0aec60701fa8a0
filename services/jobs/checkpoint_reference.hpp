// Checkpoint references of evaluation jobs: the ids GET /api/v1/checkpoints lists ("jobs/3",
// "models/paper.pt", "data/x/y.pt") and plain paths, resolved to a canonical file that must lie
// inside one of the allowed folders after symlinks are followed. No httplib, no Torch.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace isac::jobs {

// The canonical path of checkpoint `reference`: "jobs/<id>" is DATA/jobs/<id>/run/checkpoint.pt,
// "models/<file>" lies in the first of `model_folders`, "data/<file>" in `data_dir`, anything
// else is a path. Throws sim::ConfigError naming the field `policy` for a NUL byte, "..", a
// file outside every model folder and the data folder, and a missing file.
std::string resolve_checkpoint_reference(const std::string& reference,
                                         const std::vector<std::filesystem::path>& model_folders,
                                         const std::filesystem::path& data_dir);

}  // namespace isac::jobs
