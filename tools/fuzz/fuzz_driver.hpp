// The repeatable mutation loop behind every fuzz target's main() (when not built for
// libFuzzer): each input is a seed input with 1-4 random edits (a bit flipped, a byte set,
// truncated, a byte inserted, a wild 32-bit count written, a span duplicated, or the target's
// own repair, e.g. a length field made consistent again), handed to LLVMFuzzerTestOneInput.
//   TARGET [--iterations N] [--seed S] [PATH ...]
// The same seed gives the same inputs. Prints "TARGET: N inputs, ..., no crash" at the end.
// For millions of inputs run with ASAN_OPTIONS=malloc_context_size=0: ASan's depot of
// allocation stacks grows with every new stack and comes to dominate a long run.
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <random>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

namespace tracetwin::fuzz {

using Bytes = std::vector<std::uint8_t>;

struct Options {
  std::uint64_t iterations = 100000, seed = 1;
  std::vector<std::string> paths;  ///< positional arguments (seed files or folders)
};

inline Options parse_options(int argc, char** argv, const char* name) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if ((a == "--iterations" || a == "--seed") && i + 1 < argc) {
      char* end = nullptr;
      const std::uint64_t v = std::strtoull(argv[++i], &end, 10);
      if (!end || *end != '\0') {
        std::fprintf(stderr, "%s: %s expects a whole number\n", name, a.c_str());
        std::exit(2);
      }
      (a == "--iterations" ? o.iterations : o.seed) = v;
    } else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr, "usage: %s [--iterations N] [--seed S] [PATH ...]\n", name);
      std::exit(2);
    } else {
      o.paths.push_back(a);
    }
  }
  return o;
}

/// Runs o.iterations mutated inputs; `repair` (optional) is one more kind of edit; `summary`
/// (optional) adds the target's own counts to the closing line.
inline int run(const char* name, const Options& o, const std::vector<Bytes>& seeds,
               const std::function<void(Bytes&)>& repair = {},
               const std::function<std::string()>& summary = {}) {
  if (seeds.empty()) {
    std::fprintf(stderr, "%s: no seed inputs\n", name);
    return 2;
  }
  std::mt19937_64 rng(o.seed);
  auto pick = [&](std::size_t n) {
    return static_cast<std::size_t>(rng() % std::max<std::size_t>(1, n));
  };
  for (std::uint64_t it = 0; it < o.iterations; ++it) {
    Bytes p = seeds[pick(seeds.size())];
    const int edits = 1 + static_cast<int>(pick(4));
    for (int e = 0; e < edits; ++e) {
      switch (pick(repair ? 7 : 6)) {
        case 0:
          if (!p.empty()) p[pick(p.size())] ^= static_cast<std::uint8_t>(1u << pick(8));
          break;
        case 1:
          if (!p.empty()) p[pick(p.size())] = static_cast<std::uint8_t>(rng());
          break;
        case 2:
          p.resize(pick(p.size() + 1));  // truncate
          break;
        case 3:
          p.insert(p.begin() + static_cast<long>(pick(p.size() + 1)),
                   static_cast<std::uint8_t>(rng()));
          break;
        case 4:
          if (p.size() >= 8) {  // a wild 32-bit count somewhere
            const auto v = static_cast<std::uint32_t>(rng());
            std::memcpy(p.data() + pick(p.size() - 3), &v, 4);
          }
          break;
        case 5:
          if (!p.empty() && p.size() < (1u << 20)) {  // a span repeated in place
            const std::size_t a = pick(p.size()), n = 1 + pick(std::min<std::size_t>(64, p.size() - a));
            p.insert(p.begin() + static_cast<long>(a), p.begin() + static_cast<long>(a),
                     p.begin() + static_cast<long>(a + n));
          }
          break;
        case 6:
          repair(p);
          break;
      }
    }
    LLVMFuzzerTestOneInput(p.data(), p.size());
    if ((it + 1) % 1000000 == 0)  // progress, for long runs
      std::fprintf(stderr, "%s: %llu inputs\n", name, static_cast<unsigned long long>(it + 1));
  }
  std::printf("%s: %llu inputs%s, no crash\n", name,
              static_cast<unsigned long long>(o.iterations),
              summary ? (", " + summary()).c_str() : "");
  return 0;
}

}  // namespace tracetwin::fuzz
