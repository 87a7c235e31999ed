// Numbers and sizes as messages and files write them.
#pragma once

#include <cstddef>
#include <cstdio>
#include <string>

namespace drift::detail {

/// v with `digits` significant digits (%g): 17 reads back exactly, 9 is for messages.
inline std::string format_number(double v, int digits = 17) {
  char b[40];
  std::snprintf(b, sizeof b, "%.*g", digits, v);
  return b;
}

/// bytes in MiB with one decimal: "12.5 MiB".
inline std::string format_mebibytes(std::size_t bytes) {
  char b[40];
  std::snprintf(b, sizeof b, "%.1f MiB", double(bytes) / (1024.0 * 1024.0));
  return b;
}

}  // namespace drift::detail
