// Replays a fuzz target's corpus and regression inputs without libFuzzer (any compiler): every
// file given, and every file under the directories given, runs through LLVMFuzzerTestOneInput.
// Registered with ctest, so every committed finding stays a regression test of the normal build.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

int main(int argc, char** argv) {
  std::size_t n = 0;
  const auto replay = [&](const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    const std::vector<char> bytes{std::istreambuf_iterator<char>(in), {}};
    LLVMFuzzerTestOneInput(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
    ++n;
  };
  for (int a = 1; a < argc; ++a) {
    std::error_code ec;
    if (std::filesystem::is_regular_file(argv[a], ec)) {
      replay(argv[a]);
      continue;
    }
    if (!std::filesystem::is_directory(argv[a], ec)) {
      std::fprintf(stderr, "replay: %s: no such file or directory\n", argv[a]);
      return 2;
    }
    for (const auto& e : std::filesystem::recursive_directory_iterator(argv[a])) {
      if (e.is_regular_file()) replay(e.path());
    }
  }
  std::printf("replayed %zu inputs\n", n);
  return n > 0 ? 0 : 1;
}
