// Shared by the fuzz targets: inputs go through a file, as tbe_sim reads them.
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

namespace tbe::fuzz {

// A directory of this process (made once, holding a copy of scenes/panda.xml so that scenes
// including it load).
inline const std::filesystem::path& scratch_dir() {
  static const std::filesystem::path dir = [] {
    auto d = std::filesystem::temp_directory_path() / ("tbe_fuzz_" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    std::filesystem::copy_file(std::filesystem::path(TBE_SCENE_DIR) / "panda.xml", d / "panda.xml",
                               std::filesystem::copy_options::overwrite_existing);
    return d;
  }();
  return dir;
}

// Writes the input to `name` in scratch_dir() and returns its path.
inline std::filesystem::path write_input(const std::string& name, const std::uint8_t* data,
                                         std::size_t size) {
  const auto path = scratch_dir() / name;
  std::ofstream(path, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return path;
}

}  // namespace tbe::fuzz
