#pragma once
// Raw binary reading and writing of trivially copyable values and vectors for the DEM checkpoints
// (same machine, same build: no byte-order or layout conversion).

#include <algorithm>
#include <cstdint>
#include <istream>
#include <ostream>
#include <stdexcept>
#include <type_traits>
#include <vector>

namespace ntsu::soil_surrogate::dem::detail {

template <class T>
void write_pod(std::ostream& out, const T& v) {
  static_assert(std::is_trivially_copyable_v<T>);
  out.write(reinterpret_cast<const char*>(&v), sizeof(T));
}
template <class T>
void read_pod(std::istream& in, T& v) {
  static_assert(std::is_trivially_copyable_v<T>);
  in.read(reinterpret_cast<char*>(&v), sizeof(T));
  if (!in) throw std::runtime_error("checkpoint: truncated state");
}
template <class T>
void write_vec(std::ostream& out, const std::vector<T>& v) {
  const std::uint64_t n = v.size();
  write_pod(out, n);
  if (n) out.write(reinterpret_cast<const char*>(v.data()), static_cast<std::streamsize>(n * sizeof(T)));
}
/// n values, read 1 MiB at a time: a damaged count fails at the end of the bytes there are instead
/// of allocating its gigabytes first.
template <class T>
void read_n(std::istream& in, std::vector<T>& v, std::uint64_t n) {
  static_assert(std::is_trivially_copyable_v<T>);
  if (n > (std::uint64_t{1} << 34) / sizeof(T)) throw std::runtime_error("checkpoint: corrupt state");
  constexpr std::uint64_t kChunk = (std::uint64_t{1} << 20) / sizeof(T) + 1;
  v.clear();
  while (v.size() < n) {
    const std::size_t done = v.size();
    const auto add = static_cast<std::size_t>(std::min<std::uint64_t>(kChunk, n - done));
    v.resize(done + add);
    in.read(reinterpret_cast<char*>(v.data() + done), static_cast<std::streamsize>(add * sizeof(T)));
    if (!in) throw std::runtime_error("checkpoint: truncated state");
  }
}
template <class T>
void read_vec(std::istream& in, std::vector<T>& v) {
  std::uint64_t n = 0;
  read_pod(in, n);
  read_n(in, v, n);
}

}  // namespace ntsu::soil_surrogate::dem::detail
