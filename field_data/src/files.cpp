#include "ntsu/field_data/files.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <map>
#include <mutex>
#include <set>
#include <string_view>
#include <utility>
#include <vector>
#include <system_error>

namespace ntsu::field_data {
namespace fs = std::filesystem;

namespace {

std::string error_text(int err) { return std::strerror(err); }

/// Closes a descriptor when it goes out of scope (unless released).
class Fd {
 public:
  explicit Fd(int fd) : fd_(fd) {}
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  ~Fd() {
    if (fd_ >= 0) ::close(fd_);
  }
  [[nodiscard]] int get() const { return fd_; }
  /// Closes now; the close's errno (0 when it succeeded).
  int close() {
    const int fd = fd_;
    fd_ = -1;
    return ::close(fd) == 0 ? 0 : errno;
  }

 private:
  int fd_;
};

/// Writes every byte of text to fd, then fsync()s it if `sync`; 0 or the errno of the failure.
int write_all(int fd, std::string_view text, bool sync) {
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      return errno;
    }
    if (n == 0) return EIO;
    done += static_cast<std::size_t>(n);
  }
  while (sync && ::fsync(fd) != 0) {
    if (errno != EINTR) return errno;
  }
  return 0;
}

/// A temporary name beside `final_name`, unique in this process and among processes.
fs::path temp_name(const fs::path& final_name) {
  static std::atomic<unsigned long> counter{0};
  return final_name.parent_path() / ("." + final_name.filename().string() + ".tmp-" +
                                     std::to_string(static_cast<long>(::getpid())) + "-" +
                                     std::to_string(counter.fetch_add(1)));
}

/// The writer pid of a temporary's name rest "<pid>-<n>" (0 when it is not one).
long temporary_pid(std::string_view rest) {
  const std::size_t dash = rest.find('-');
  if (dash == 0 || dash == std::string_view::npos || dash > 18) return 0;
  long pid = 0;
  for (char c : rest.substr(0, dash)) {
    if (c < '0' || c > '9') return 0;
    pid = pid * 10 + (c - '0');
  }
  return pid;
}

/// Other processes' temporaries of each file of one directory (".<name>.tmp-<pid>-<n>"), listed
/// once: a directory of a sweep's thousands of run records would otherwise be listed again for
/// every record written.
struct DirectoryTemporaries {
  dev_t device = 0;
  ino_t inode = 0;
  std::map<std::string, std::vector<std::pair<std::string, long>>> by_file;  ///< name -> (temporary, pid)
};

/// Removes the temporaries of `final_name` that a killed writer left behind (".<name>.tmp-<pid>-<n>"
/// whose process no longer runs): a SIGKILL or a power cut between open() and rename() leaves one, and
/// the next write of the same file clears it. A live writer's (its pid exists) is left alone. Each
/// directory is listed once per process (again when it has been replaced), so a temporary left by
/// another process killed after that listing is cleared by the next process that writes the file.
void remove_stale_temporaries(const fs::path& final_name) {
  static std::mutex mutex;
  static std::map<std::string, DirectoryTemporaries> listed;  // by directory
  const fs::path dir = final_name.parent_path().empty() ? fs::path(".") : final_name.parent_path();
  struct stat st {};
  if (::stat(dir.c_str(), &st) != 0) return;
  const std::lock_guard<std::mutex> lock(mutex);
  DirectoryTemporaries& d = listed[dir.string()];
  if (d.device != st.st_dev || d.inode != st.st_ino) {
    d = DirectoryTemporaries{st.st_dev, st.st_ino, {}};
    std::error_code ec;
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
      const std::string name = it->path().filename().string();
      const std::size_t tmp = name.rfind(".tmp-");
      if (name.size() < 2 || name[0] != '.' || tmp == std::string::npos || tmp < 2) continue;
      const long pid = temporary_pid(std::string_view(name).substr(tmp + 5));
      if (pid <= 0 || pid == static_cast<long>(::getpid())) continue;
      d.by_file[name.substr(1, tmp - 1)].emplace_back(name, pid);
    }
  }
  const auto it = d.by_file.find(final_name.filename().string());
  if (it == d.by_file.end()) return;
  auto& temporaries = it->second;
  std::erase_if(temporaries, [&](const std::pair<std::string, long>& t) {
    if (::kill(static_cast<pid_t>(t.second), 0) == 0 || errno != ESRCH) return false;  // its writer runs
    ::unlink((dir / t.first).c_str());
    return true;
  });
  if (temporaries.empty()) d.by_file.erase(it);
}

/// fsync of a directory, so that the renames in it survive a crash. File systems that cannot sync
/// a directory (EINVAL) are accepted.
int sync_directory(const fs::path& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return errno;
  Fd guard(fd);
  int err = 0;
  while (::fsync(fd) != 0) {
    if (errno == EINTR) continue;
    if (errno != EINVAL) err = errno;
    break;
  }
  const int close_err = guard.close();
  return err ? err : close_err;
}

}  // namespace

std::string read_text_file(const fs::path& file, std::string_view what) {
  const std::string name = file.string();
  std::error_code ec;
  if (fs::is_directory(file, ec)) {
    throw InputError(name + ": is a directory, not a " + std::string(what));
  }
  const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    throw InputError(name + ": cannot open " + std::string(what) + " for reading: " + error_text(errno));
  }
  Fd guard(fd);
  std::string text;
  char buffer[65536];
  for (;;) {
    const ssize_t n = ::read(fd, buffer, sizeof buffer);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw InputError(name + ": cannot read " + std::string(what) + ": " + error_text(errno));
    }
    if (n == 0) break;
    text.append(buffer, static_cast<std::size_t>(n));
  }
  return text;
}

void write_file_atomically(const fs::path& file, std::string_view text, Durability durability) {
  if (file.filename().empty()) throw OutputError("cannot write '" + file.string() + "': not a file name");
  const fs::path dir = file.parent_path().empty() ? fs::path(".") : file.parent_path();
  write_files_atomically(dir, {{file.filename().string(), std::string(text)}}, durability);
}

namespace {

/// Creates dir and its missing parents; the ones it made, innermost first. Throws OutputError.
std::vector<fs::path> make_directory(const fs::path& dir) {
  std::vector<fs::path> missing;
  std::error_code ec;
  for (fs::path p = dir; !p.empty() && !fs::exists(p, ec); p = p.parent_path()) {
    missing.push_back(p);
    if (p == p.parent_path()) break;
  }
  fs::create_directories(dir, ec);
  if (ec) throw OutputError("output directory " + dir.string() + ": " + ec.message());
  if (!fs::is_directory(dir, ec)) {
    throw OutputError("output directory " + dir.string() + ": exists and is not a directory");
  }
  return missing;
}

}  // namespace

StreamedFile::StreamedFile(const fs::path& dir, const std::string& name) {
  created_ = make_directory(dir);
  final_ = dir / name;
  const auto fail = [&](int err) {
    for (const fs::path& d : created_) ::rmdir(d.c_str());
    throw OutputError("cannot write " + final_.string() + ": " + error_text(err));
  };
  if (name.empty() || final_.filename().empty()) fail(EINVAL);
  remove_stale_temporaries(final_);
  temp_ = temp_name(final_);
  fd_ = ::open(temp_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_NOFOLLOW | O_CLOEXEC, 0644);
  if (fd_ < 0) fail(errno);
}

StreamedFile::~StreamedFile() {
  if (fd_ >= 0) ::close(fd_);
  if (committed_) return;
  ::unlink(temp_.c_str());
  for (const fs::path& d : created_) ::rmdir(d.c_str());  // only an empty one goes
}

void StreamedFile::append(std::string_view text) {
  if (fd_ < 0) throw OutputError("cannot write " + final_.string() + ": already closed");
  if (const int err = write_all(fd_, text, false)) {
    throw OutputError("cannot write " + final_.string() + ": " + error_text(err));
  }
}

void write_files_atomically(const fs::path& dir,
                            const std::vector<std::pair<std::string, std::string>>& files,
                            Durability durability, const std::vector<StreamedFile*>& streamed) {
  const bool sync = durability == Durability::power_loss;
  make_directory(dir);

  std::vector<fs::path> finals, temps;
  const auto fail = [&](const std::string& message) {
    for (const auto& t : temps) ::unlink(t.c_str());
    throw OutputError(message);
  };
  for (StreamedFile* f : streamed) {
    temps.push_back(f->temp_);
    finals.push_back(f->final_);
    if (f->fd_ < 0) fail("cannot write " + f->final_.string() + ": already closed");
    int err = sync ? write_all(f->fd_, {}, true) : 0;
    const int close_err = ::close(f->fd_) == 0 ? 0 : errno;
    f->fd_ = -1;
    if (!err) err = close_err;
    if (err) fail("cannot write " + f->final_.string() + ": " + error_text(err));
  }
  for (const auto& [name, text] : files) {
    const fs::path final_name = dir / name;
    if (name.empty() || final_name.filename().empty()) fail("cannot write '" + final_name.string() + "': not a file name");
    remove_stale_temporaries(final_name);
    const fs::path tmp = temp_name(final_name);
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_NOFOLLOW | O_CLOEXEC, 0644);
    if (fd < 0) fail("cannot write " + final_name.string() + ": " + error_text(errno));
    temps.push_back(tmp);
    finals.push_back(final_name);
    Fd guard(fd);
    int err = write_all(fd, text, sync);
    const int close_err = guard.close();
    if (!err) err = close_err;
    if (err) fail("cannot write " + final_name.string() + ": " + error_text(err));
  }

  // Every final name must take a file before the first rename.
  for (const fs::path& f : finals) {
    struct stat st {};
    if (::lstat(f.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) {
      fail("cannot write " + f.string() + ": " + error_text(EISDIR));
    }
  }
  for (std::size_t i = 0; i < finals.size(); ++i) {
    if (::rename(temps[i].c_str(), finals[i].c_str()) != 0) {
      const int err = errno;
      temps.erase(temps.begin(), temps.begin() + static_cast<std::ptrdiff_t>(i));
      fail("cannot write " + finals[i].string() + ": " + error_text(err));
    }
  }
  temps.clear();
  for (StreamedFile* f : streamed) f->committed_ = true;

  if (!sync) return;
  std::set<fs::path> dirs;
  for (const fs::path& f : finals) dirs.insert(f.parent_path());
  for (const fs::path& d : dirs) {
    if (const int err = sync_directory(d)) {
      throw OutputError("cannot write into " + d.string() + ": syncing the directory failed: " + error_text(err));
    }
  }
}

}  // namespace ntsu::field_data
