// libFuzzer harness of one mesh reader (PLY, OBJ, STL, OFF or XYZ, chosen at compile time by
// HEAD_RECON_FUZZ_FORMAT): the reader gets the input as a file's content, as load_mesh gives
// it, and the Soup it returns is checked as load_mesh checks it. Bad input must end in
// InvalidInput; anything else (a crash, a sanitizer report, another exception, a hang) is a
// finding.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "head_recon/exceptions.h"
#include "head_recon/io.h"
#include "io_formats.h"

namespace {

// A message is one line of printable ASCII: raw bytes of the input are never echoed.
void check_message(const head_recon::InvalidInput& e) {
  for (const char* c = e.what(); *c; ++c) {
    const auto u = static_cast<unsigned char>(*c);
    if (u < 0x20 || u >= 0x7f) __builtin_trap();
  }
}

using head_recon::io_detail::Soup;

Soup read(std::string_view data) {
  const head_recon::LoadOptions options;
  const std::string file = "fuzz." HEAD_RECON_FUZZ_FORMAT;
  const std::string_view format = HEAD_RECON_FUZZ_FORMAT;
  if (format == "ply") return head_recon::io_detail::read_ply(file, data, options);
  if (format == "obj") return head_recon::io_detail::read_obj(file, data, options);
  if (format == "stl") return head_recon::io_detail::read_stl(file, data, options);
  if (format == "off") return head_recon::io_detail::read_off(file, data, options);
  return head_recon::io_detail::read_xyz(file, data, options);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* bytes, std::size_t size) {
  const std::string_view data(reinterpret_cast<const char*>(bytes), size);
  try {
    const Soup soup = read(data);
    // The invariants io.cpp relies on when it turns a Soup into a Mesh.
    if (soup.positions.size() % 3 != 0 || soup.faces.size() % 4 != 0) __builtin_trap();
    const size_t n = soup.vertex_count();
    for (size_t c = 0; c < soup.faces.size(); ++c) {
      const int v = soup.faces[c];
      if (v >= static_cast<long long>(n) || (v < 0 && !(c % 4 == 3 && v == -1))) __builtin_trap();
    }
    if (!soup.normals.empty() && soup.normals.size() != soup.positions.size()) __builtin_trap();
    if (!soup.colors.empty() && soup.colors.size() != soup.positions.size()) __builtin_trap();
  } catch (const head_recon::InvalidInput& e) {
    check_message(e);
  }
  return 0;
}
