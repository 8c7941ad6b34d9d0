#include "ntsu/support/checkpoint.hpp"

#include <fmt/format.h>

#include <stdexcept>
#include <system_error>

#include "ntsu/errors.hpp"
#include "ntsu/field_data/files.hpp"
#include "ntsu/field_data/reference_data.hpp"

namespace ntsu::studies {
namespace fs = std::filesystem;

namespace {

void require_one_directory(const CheckpointFiles& f) {
  if (f.state.parent_path() != f.record.parent_path())
    throw std::invalid_argument("checkpoint: the state and its record must lie in one directory");
}

/// The inputs that differ, one line each: "  /setup/seed: saved 1, now 2" (the first 20).
std::string input_differences(const nlohmann::json& saved, const nlohmann::json& now) {
  const auto value_at = [](const nlohmann::json& j, const nlohmann::json::json_pointer& at) {
    return j.contains(at) ? j.at(at).dump() : std::string("(none)");
  };
  std::string out;
  int shown = 0;
  const nlohmann::json patch = nlohmann::json::diff(saved, now);
  for (const auto& op : patch) {
    if (++shown > 20) {
      out += fmt::format("\n  ... and {} more", patch.size() - 20);
      break;
    }
    const nlohmann::json::json_pointer at(op["path"].get<std::string>());
    out += fmt::format("\n  {}: saved {}, now {}", at.to_string().empty() ? "(all)" : at.to_string(), value_at(saved, at),
                       value_at(now, at));
  }
  return out;
}

}  // namespace

void check_resume(const CheckpointFiles& f, bool resume, const std::string& what) {
  std::error_code ec;
  const bool have = fs::exists(f.state, ec);
  if (resume && !have)
    throw InputError(fmt::format("--resume: no checkpoint of a {} to continue ({} does not exist)", what, f.state.string()));
  if (!resume && have)
    throw InputError(fmt::format("{}: an unfinished {} is saved there; add --resume to continue it, or delete {} and {} to "
                                 "start again",
                                 f.state.string(), what, f.state.string(), f.record.string()));
}

void save_checkpoint(const CheckpointFiles& f, const nlohmann::json& inputs, std::string state_bytes) {
  require_one_directory(f);
  nlohmann::json record;
  record["inputs"] = inputs;
  record["checkpoint_bin_sha256"] = field_data::sha256_hex(state_bytes);
  // The two files are renamed one after the other, the record first: a process killed between
  // the renames leaves the new record beside the state before it. The record names that state's
  // checksum too, so a resume continues from it (an earlier checkpoint of the same job) instead
  // of refusing the pair.
  std::error_code ec;
  if (fs::exists(f.state, ec)) {
    try {
      record["previous_checkpoint_bin_sha256"] = field_data::sha256_hex(field_data::read_text_file(f.state, "checkpoint"));
    } catch (const std::exception&) {  // unreadable: no earlier state to fall back on
    }
  }
  const fs::path dir = f.state.parent_path().empty() ? fs::path(".") : f.state.parent_path();
  field_data::write_files_atomically(dir, {{f.record.filename().string(), record.dump(1) + "\n"},
                                           {f.state.filename().string(), std::move(state_bytes)}});
}

std::string load_checkpoint(const CheckpointFiles& f, const nlohmann::json& inputs) {
  // The record holds the inputs and the SHA-256 of the state: a damaged or foreign state is refused.
  nlohmann::json saved;
  try {
    saved = nlohmann::json::parse(field_data::read_text_file(f.record, "checkpoint record"));
  } catch (const std::exception&) {  // missing or not JSON: refused just below, naming the file
  }
  if (!saved.is_object() || !saved.contains("inputs") || !saved.contains("checkpoint_bin_sha256") ||
      !saved["checkpoint_bin_sha256"].is_string())
    throw InputError(fmt::format("{}: unreadable or incomplete; the checkpoint cannot be matched to the inputs "
                                 "(delete {} and {} to start again)",
                                 f.record.string(), f.record.string(), f.state.string()));
  if (saved["inputs"] != inputs)
    throw InputError(fmt::format("--resume: the checkpoint {} was made with other inputs:{}", f.state.string(),
                                 input_differences(saved["inputs"], inputs)));
  std::string bytes = field_data::read_text_file(f.state, "checkpoint");
  const std::string sha = field_data::sha256_hex(bytes);
  const auto previous = saved.find("previous_checkpoint_bin_sha256");
  const bool earlier = previous != saved.end() && previous->is_string() && sha == previous->get<std::string>();
  if (sha != saved["checkpoint_bin_sha256"].get<std::string>() && !earlier)
    throw InputError(fmt::format("{}: damaged: its SHA-256 differs from the one {} recorded (delete both to start again)",
                                 f.state.string(), f.record.filename().string()));
  return bytes;
}

void remove_checkpoint(const CheckpointFiles& f) {
  std::error_code ec;
  fs::remove(f.state, ec);
  fs::remove(f.record, ec);
}

std::optional<nlohmann::ordered_json> read_finished_record(const fs::path& file, const nlohmann::ordered_json& inputs,
                                                         const std::string& what) {
  std::error_code ec;
  if (!fs::exists(file, ec)) return std::nullopt;
  try {
    nlohmann::ordered_json j = nlohmann::ordered_json::parse(field_data::read_text_file(file, what));
    if (j.at("inputs") != inputs || j.at("status") != "ok") return std::nullopt;
    return j;
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

}  // namespace ntsu::studies
