#pragma once
/// The one way to join strings, above all the problem lists that become an InputError's message.
/// Header-only, beside errors.hpp, so that every library can use it without linking anything.

#include <string>
#include <string_view>
#include <vector>

namespace ntsu {

/// items[0] + sep + items[1] + ...; one allocation, however many items.
[[nodiscard]] inline std::string join(const std::vector<std::string>& items, std::string_view sep) {
  std::size_t size = 0;
  for (const auto& x : items) size += x.size() + sep.size();
  std::string out;
  out.reserve(size);
  for (std::size_t i = 0; i < items.size(); ++i) {
    if (i) out += sep;
    out += items[i];
  }
  return out;
}

/// One problem a line.
[[nodiscard]] inline std::string join_lines(const std::vector<std::string>& items) { return join(items, "\n"); }

/// A heading, then one indented problem a line: "head\n  p1\n  p2".
[[nodiscard]] inline std::string join_problems(std::string_view head, const std::vector<std::string>& problems) {
  std::string out(head);
  if (!problems.empty()) out += "\n  " + join(problems, "\n  ");
  return out;
}

}  // namespace ntsu
