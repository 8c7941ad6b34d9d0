// The replay driver of the ordinary build: feeds every file of the directories (or the files) given on
// the command line to the target's LLVMFuzzerTestOneInput, in name order, so that the seed corpora and
// every crash found (regressions/<name>/) stay tests of the suite (ctest -L fuzz). Fails when an
// argument is missing or a directory is empty; a finding aborts (fuzz_support.hpp), naming the file
// on the line before.
//
// usage: fuzz_replay_<name> DIR_OR_FILE...

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <system_error>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

namespace {

bool replay(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    std::fprintf(stderr, "%s: cannot open file for reading\n", file.c_str());
    return false;
  }
  const std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::fprintf(stderr, "replay %s (%zu bytes)\n", file.c_str(), bytes.size());
  std::fflush(stderr);
  // a copy of exactly `size` bytes, so that AddressSanitizer sees a read past the input
  std::vector<std::uint8_t> input(bytes.begin(), bytes.end());
  LLVMFuzzerTestOneInput(input.empty() ? nullptr : input.data(), input.size());
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s DIR_OR_FILE...\n", argv[0]);
    return 2;
  }
  std::size_t total = 0;
  for (int a = 1; a < argc; ++a) {
    const std::filesystem::path arg(argv[a]);
    std::error_code ec;
    if (std::filesystem::is_regular_file(arg, ec)) {
      if (!replay(arg)) return 1;
      ++total;
      continue;
    }
    if (!std::filesystem::is_directory(arg, ec)) {
      std::fprintf(stderr, "%s: no such file or directory\n", arg.c_str());
      return 1;
    }
    std::vector<std::filesystem::path> files;
    for (const auto& e : std::filesystem::directory_iterator(arg, ec)) {
      if (e.is_regular_file(ec)) files.push_back(e.path());
    }
    if (ec) {
      std::fprintf(stderr, "%s: cannot list the directory: %s\n", arg.c_str(), ec.message().c_str());
      return 1;
    }
    if (files.empty()) {
      std::fprintf(stderr, "%s: empty directory (a corpus needs at least one input)\n", arg.c_str());
      return 1;
    }
    std::sort(files.begin(), files.end());
    for (const auto& f : files) {
      if (!replay(f)) return 1;
    }
    std::fprintf(stderr, "%s: %zu inputs replayed\n", arg.c_str(), files.size());
    total += files.size();
  }
  std::printf("%zu inputs replayed, no findings\n", total);
  return 0;
}
