#pragma once
/// The one file reader and the one atomic writer of ntsu (every input file is read, and every
/// output file is written, through these; no other dependencies, so every library can use them).
///
/// Reading: the whole file as bytes. Errors are InputError naming the file:
///   "units/x.toml: is a directory, not a card file"
///   "runs.csv: cannot open file for reading: No such file or directory"
///
/// Writing: each file is written beside its final name as a hidden temporary
/// (".<name>.tmp-<pid>-<n>"), fsync()ed (unless Durability::process_death), and only when every file of the call is complete are they
/// renamed over their final names (an existing file is replaced whole, never truncated in place)
/// and the directory fsync()ed. On any failure (a full disk, a directory where a file should go,
/// an unwritable directory) the temporaries are removed and OutputError names the file; no final
/// name then holds a partial file, and an old file keeps its old content. The final names are
/// checked before the first rename, so a failure found then leaves every old file as it was; only
/// a rename failing after that (rare: the directory changed meanwhile) leaves the files renamed
/// before it in place (each complete).

#include "ntsu/errors.hpp"
#include <filesystem>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace ntsu::field_data {

/// The whole file. `what` names it in messages ("card file", "factors file", ...). Throws
/// InputError naming the file (missing, a directory, unreadable).
[[nodiscard]] std::string read_text_file(const std::filesystem::path& file,
                                         std::string_view what = "file");

/// What a write survives.
enum class Durability {
  /// A power cut or a system crash as well (the default): each file is fsync()ed before its
  /// rename, and the directory after.
  power_loss,
  /// A killed process only (SIGKILL, a crash of ntsu): the write is as atomic as ever (the old
  /// file or the new one, whole, under the final name), but nothing is fsync()ed, so a power cut
  /// may leave the file empty or missing. For files that are a cache of work redone when one is
  /// missing or damaged: a sweep's per-run records, whose fsync cost more than the run (1.5 ms
  /// here).
  process_death,
};

/// Writes `text` as `file` atomically (see above); the file's directory must exist or is created.
/// Throws OutputError naming the file.
void write_file_atomically(const std::filesystem::path& file, std::string_view text,
                           Durability durability = Durability::power_loss);

class StreamedFile;

/// Writes every (name, text) into `dir` (creating it), all renamed only when all are complete (see
/// above). A name may hold a sub-path ("vtk/a.vtk") whose directory exists. `streamed`: files of
/// the same directory already written in pieces (below), fsync()ed (unless process_death) and
/// renamed with the others. Throws OutputError.
void write_files_atomically(const std::filesystem::path& dir,
                            const std::vector<std::pair<std::string, std::string>>& files,
                            Durability durability = Durability::power_loss,
                            const std::vector<StreamedFile*>& streamed = {});

/// A file of a later write_files_atomically call, written in pieces before it (a long run's time
/// series, written while the run goes). Its temporary (".<name>.tmp-<pid>-<n>", as above) is
/// opened at construction, creating `dir` if needed; append() writes to it; the call above renames
/// it with the other files. Destroyed before that (the run failed, an exception), it removes its
/// temporary and the directories it created, if they are empty. Throws OutputError naming the file.
class StreamedFile {
 public:
  StreamedFile(const std::filesystem::path& dir, const std::string& name);
  ~StreamedFile();
  StreamedFile(const StreamedFile&) = delete;
  StreamedFile& operator=(const StreamedFile&) = delete;

  void append(std::string_view text);
  [[nodiscard]] const std::filesystem::path& final_name() const { return final_; }

 private:
  friend void write_files_atomically(const std::filesystem::path&,
                                     const std::vector<std::pair<std::string, std::string>>&,
                                     Durability, const std::vector<StreamedFile*>&);
  std::filesystem::path final_, temp_;
  std::vector<std::filesystem::path> created_;  ///< directories made for it, innermost first
  int fd_ = -1;
  bool committed_ = false;
};

}  // namespace ntsu::field_data
