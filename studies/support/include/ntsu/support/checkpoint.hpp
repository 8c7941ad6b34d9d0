#pragma once
/// The one checkpoint of ntsu's long jobs (cone test, bed, co-simulation): the job's state as a binary
/// file, and beside it (same directory) a JSON record of the inputs it was made with and the state's
/// SHA-256:
///   record = {"inputs": {...}, "checkpoint_bin_sha256": "<hex>", "previous_checkpoint_bin_sha256": "<hex>"}
/// Both are written by field_data's one atomic writer, each file whole or not at all, the record
/// renamed first. A process killed between the two renames (SIGKILL, the OOM killer) leaves the new
/// record beside the previous state, whose checksum the record also holds: the resume continues
/// from that earlier checkpoint. A resume is refused, never trusted, when the record is unreadable,
/// the inputs differ or the state's checksum matches neither; every refusal is an InputError naming
/// the file.

#include <filesystem>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

namespace ntsu::studies {

/// A checkpoint: a binary state file and, beside it (same directory), a JSON record of the inputs and the state's SHA-256.
struct CheckpointFiles { std::filesystem::path state, record; };
/// Refuses (InputError) --resume without a checkpoint, and a checkpoint left there without --resume (telling to add --resume or delete the files). `what` names the job ("cone test", "bed").
void check_resume(const CheckpointFiles& f, bool resume, const std::string& what);
/// Saves both files atomically.
void save_checkpoint(const CheckpointFiles& f, const nlohmann::json& inputs, std::string state_bytes);
/// Reads and verifies; InputError naming the file when the record is unreadable, the inputs differ (saved and now shown), or the state's SHA-256 differs. Returns the state bytes.
/// The inputs that differ are listed by JSON pointer, "  /setup/seed: saved 1, now 2".
[[nodiscard]] std::string load_checkpoint(const CheckpointFiles& f, const nlohmann::json& inputs);
void remove_checkpoint(const CheckpointFiles& f);

/// A finished piece of a long job (a tool test, a cone test of a calibration) kept as a JSON record
/// {"inputs": {...}, "status": "ok", ...}: the record, when the file exists, parses and holds these
/// inputs and "ok"; none otherwise, and the piece is then done again (a damaged or foreign record
/// is never trusted). `what` names the record in a read error.
[[nodiscard]] std::optional<nlohmann::ordered_json> read_finished_record(const std::filesystem::path& file,
                                                                       const nlohmann::ordered_json& inputs,
                                                                       const std::string& what);

}  // namespace ntsu::studies
