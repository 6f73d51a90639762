// libFuzzer harness of the readers that take a path: landmark files (the first input byte
// picks .json, .ljson, .npy, .csv or .txt; the rest is the file) and the template loader
// (the input is generic_head.json in a folder holding a copy of the generic head's mesh and
// small_template/small_head.obj, the 15-vertex mesh of the seed small_head.json: a seed that
// reads the generic's 6,489 vertices on every execution runs at some 75 a second, one on the
// small mesh at thousands). HEAD_RECON_FUZZ_TEMPLATE selects the template loader. Bad input
// must end in InvalidInput.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "head_recon/exceptions.h"
#include "head_recon/head_template.h"
#include "head_recon/landmarks.h"

namespace {

// A message is one line of printable ASCII: raw bytes of the input are never echoed.
void check_message(const head_recon::InvalidInput& e) {
  for (const char* c = e.what(); *c; ++c) {
    const auto u = static_cast<unsigned char>(*c);
    if (u < 0x20 || u >= 0x7f) __builtin_trap();
  }
}

namespace fs = std::filesystem;

// A private folder in /dev/shm (or the temp folder) for the file under test.
const fs::path& work_dir() {
  static const fs::path dir = [] {
    fs::path base = fs::exists("/dev/shm") ? fs::path("/dev/shm") : fs::temp_directory_path();
    fs::path d = base / ("head_recon_fuzz_" + std::to_string(::getpid()));
    fs::create_directories(d);
#ifdef HEAD_RECON_FUZZ_TEMPLATE
    fs::copy_file(fs::path(HEAD_RECON_TEMPLATE_DIR) / "generic_head.obj", d / "generic_head.obj",
                  fs::copy_options::overwrite_existing);
    fs::copy_file(fs::path(HEAD_RECON_FUZZ_DIR) / "small_template" / "small_head.obj",
                  d / "small_head.obj", fs::copy_options::overwrite_existing);
#endif
    return d;
  }();
  return dir;
}

void write(const fs::path& path, const std::uint8_t* bytes, std::size_t size) {
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(bytes),
                                              static_cast<std::streamsize>(size));
}

}  // namespace

#ifdef HEAD_RECON_FUZZ_TEMPLATE
// The small seed must load: a seed that no longer matches the loader would leave the fuzzer
// mutating an input every check refuses.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  fs::copy_file(fs::path(HEAD_RECON_FUZZ_DIR) / "small_template" / "small_head.json",
                work_dir() / "small_head.json", fs::copy_options::overwrite_existing);
  head_recon::load_template((work_dir() / "small_head.json").string());
  fs::remove(work_dir() / "small_head.json");
  return 0;
}
#endif

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* bytes, std::size_t size) {
#ifdef HEAD_RECON_FUZZ_TEMPLATE
  const fs::path json = work_dir() / "generic_head.json";
  write(json, bytes, size);
  try {
    head_recon::load_template(json.string());
  } catch (const head_recon::InvalidInput& e) {
    check_message(e);
  }
#else
  static const head_recon::HeadTemplate t = head_recon::load_template(HEAD_RECON_TEMPLATE_DIR);
  if (size == 0) return 0;
  static const char* const kExtensions[] = {".json", ".ljson", ".npy", ".csv", ".txt"};
  const fs::path path = work_dir() / (std::string("landmarks") + kExtensions[bytes[0] % 5]);
  write(path, bytes + 1, size - 1);
  try {
    const head_recon::Landmarks landmarks = head_recon::load_landmarks(path.string(), t);
    head_recon::check_landmark_layout(landmarks, t);
    head_recon::complete_key_points(landmarks, t);
  } catch (const head_recon::InvalidInput& e) {
    check_message(e);
  }
  fs::remove(path);
#endif
  return 0;
}
