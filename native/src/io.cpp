// load_mesh and save_mesh: the format follows the extension; each format's reader and
// writer is a file of its own (io_obj.cpp, io_ply.cpp, io_stl.cpp, io_off.cpp,
// io_xyz.cpp), and every reader's Soup becomes a Mesh here.
//
// The readers are the project's own instead of OpenMesh's because OpenMesh's reader
// reports success on invalid input: it silently drops a `v nan 1 0` line (shifting every
// later face index), drops faces with out-of-range indices, and duplicates vertices to
// resolve non-manifold edges, which changes a template's vertex order. These readers keep
// vertices and faces exactly in file order and reject every such file with a one-line
// message naming the file and the problem. Each file is read with one fread into memory;
// numbers are parsed in place by parse_double/parse_integer (number_parse.h, on
// std::from_chars). docs/design.md, "Why the readers are our own", compares these readers
// with maintained ones.
#include "head_recon/io.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <sys/stat.h>
#include <unistd.h>
#include <atomic>
#include <memory>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "io_formats.h"
#include "io_text.h"

namespace head_recon {

namespace {

using io_detail::fail;
using io_detail::Soup;

// --- files ----------------------------------------------------------------------------

struct FileCloser {
  void operator()(std::FILE* file) const { std::fclose(file); }
};
using FilePtr = std::unique_ptr<std::FILE, FileCloser>;

std::string read_file(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) fail(path, "cannot open file (it is a directory)");
  errno = 0;
  FilePtr file(std::fopen(path.c_str(), "rb"));
  if (!file) fail(path, std::string("cannot open file (") + std::strerror(errno) + ")");
  if (std::fseek(file.get(), 0, SEEK_END) != 0) fail(path, "cannot read file (not seekable)");
  const long size = std::ftell(file.get());
  if (size < 0) fail(path, std::string("cannot read file (") + std::strerror(errno) + ")");
  std::rewind(file.get());
  std::string data(static_cast<size_t>(size), '\0');
  if (size > 0 && std::fread(data.data(), 1, data.size(), file.get()) != data.size()) {
    fail(path, std::string("cannot read file (") + std::strerror(errno) + ")");
  }
  return data;
}

// --- formats --------------------------------------------------------------------------

// One row a format: its extension, reader and writer (io_formats.h).
struct FormatIo {
  const char* extension;
  Soup (*read)(const std::string& file, std::string_view data, const LoadOptions& options);
  std::string (*write)(const std::string& path, const Mesh& mesh, const SaveOptions& options);
  // Whether a file of white space only is "no vertices (empty input)" (STL's reader has
  // its own messages: "no triangles" for no bytes, "not an STL file" for white space).
  bool blank_is_empty;
};

const FormatIo kFormats[] = {
    {".obj", io_detail::read_obj, io_detail::write_obj, true},
    {".ply", io_detail::read_ply, io_detail::write_ply, true},
    {".stl", io_detail::read_stl, io_detail::write_stl, false},
    {".off", io_detail::read_off, io_detail::write_off, true},
    {".xyz", io_detail::read_xyz, io_detail::write_xyz, true},
};

// The format named by the path's extension (case-insensitive); fails for any other.
const FormatIo& format_of(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  for (const FormatIo& format : kFormats) {
    if (ext == format.extension) return format;
  }
  fail(path, (ext.empty() ? std::string("no file extension ")
                          : "unsupported extension '" + ext + "' ") +
                 "(use .obj, .ply, .stl, .off or .xyz)");
}

// --- assembling a Mesh ------------------------------------------------------------------

Eigen::MatrixXd matrix_from(const std::vector<double>& flat, Eigen::Index cols) {
  const Eigen::Index rows = static_cast<Eigen::Index>(flat.size()) / cols;
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  return Eigen::Map<const RowMajor>(flat.data(), rows, cols);
}

Eigen::MatrixXi faces_from(const std::vector<int>& flat, bool quads) {
  const Eigen::Index rows = static_cast<Eigen::Index>(flat.size() / 4);
  Eigen::MatrixXi F(rows, quads ? 4 : 3);
  for (Eigen::Index f = 0; f < rows; ++f) {
    for (Eigen::Index k = 0; k < F.cols(); ++k) F(f, k) = flat[static_cast<size_t>(4 * f + k)];
  }
  return F;
}

Mesh to_mesh(const Soup& soup, const LoadOptions& options) {
  Mesh mesh;
  mesh.V = matrix_from(soup.positions, 3);
  bool quads = false;
  for (size_t f = 0; f < soup.faces.size() / 4; ++f) quads = quads || soup.faces[4 * f + 3] >= 0;
  mesh.F = soup.faces.empty() ? Eigen::MatrixXi(0, 3) : faces_from(soup.faces, quads);
  if (options.read_attributes) {
    if (!soup.normals.empty()) mesh.N = matrix_from(soup.normals, 3);
    if (!soup.colors.empty()) mesh.C = matrix_from(soup.colors, 3);
  }
  if (!soup.uvs.empty() && !soup.face_uvs.empty()) {
    mesh.UV = matrix_from(soup.uvs, 2);
    mesh.FUV = faces_from(soup.face_uvs, quads);
  }
  return mesh;
}

// --- checks before saving -------------------------------------------------------------

void check_for_save(const std::string& path, const Mesh& mesh) {
  validate_mesh(mesh, path);
  auto check_rows = [&](const Eigen::MatrixXd& M, const char* name) {
    if (M.rows() > 0 && (M.rows() != mesh.V.rows() || M.cols() != 3)) {
      fail(path, std::string(name) + " must be #V by 3 (" + std::to_string(mesh.V.rows()) +
                     " by 3), got " + std::to_string(M.rows()) + " by " + std::to_string(M.cols()));
    }
    if (!M.allFinite()) fail(path, std::string(name) + " hold NaN or Inf");
  };
  check_rows(mesh.N, "normals");
  check_rows(mesh.C, "colours");
  if (mesh.has_uvs()) {
    if (mesh.UV.cols() != 2)
      fail(path, "texture coordinates must be #T by 2, got " + std::to_string(mesh.UV.cols()) +
                     " columns");
    if (!mesh.UV.allFinite()) fail(path, "texture coordinates hold NaN or Inf");
    if (mesh.FUV.rows() != mesh.F.rows() || mesh.FUV.cols() != mesh.F.cols()) {
      fail(path, "FUV must have the shape of F");
    }
    for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
      for (int k = 0; k < face_size(mesh.F, f); ++k) {
        if (mesh.FUV(f, k) < 0 || mesh.FUV(f, k) >= mesh.UV.rows()) {
          fail(path, "FUV of face " + std::to_string(f) + " refers to texture coordinate " +
                         std::to_string(mesh.FUV(f, k)) + ", outside 0.." +
                         std::to_string(mesh.UV.rows() - 1));
        }
      }
    }
  }
}

}  // namespace

Mesh load_mesh(const std::string& path, const LoadOptions& options) {
  const FormatIo& format = format_of(path);
  const std::string data = read_file(path);
  const std::string_view text(data);
  if (format.blank_is_empty && text.find_first_not_of(" \t\r\n") == std::string_view::npos) {
    fail(path, "no vertices (empty input)");
  }
  // A UTF-8 byte-order mark (from Windows editors) is not content; STL is binary.
  const std::string_view kBom = "\xEF\xBB\xBF";
  const std::string_view content =
      format.blank_is_empty && text.substr(0, kBom.size()) == kBom ? text.substr(kBom.size()) : text;
  Mesh mesh = to_mesh(format.read(path, content, options), options);
  validate_mesh(mesh, path);
  return mesh;
}

void save_mesh(const std::string& path, const Mesh& mesh, const SaveOptions& options) {
  const FormatIo& format = format_of(path);
  check_for_save(path, mesh);
  write_file_atomically(path, format.write(path, mesh, options));
}

namespace {

// Closes a POSIX descriptor and removes the temporary file unless released.
class PendingFile {
 public:
  PendingFile(int fd, std::string path) : fd_(fd), path_(std::move(path)) {}
  PendingFile(const PendingFile&) = delete;
  PendingFile& operator=(const PendingFile&) = delete;
  ~PendingFile() {
    if (fd_ >= 0) ::close(fd_);
    if (!path_.empty()) ::unlink(path_.c_str());
  }
  int fd() const { return fd_; }
  /// Closes the descriptor; false (errno set) when close reports a failed write.
  bool close() {
    const int fd = fd_;
    fd_ = -1;
    return ::close(fd) == 0;
  }
  void keep() { path_.clear(); }

 private:
  int fd_;
  std::string path_;
};

[[noreturn]] void fail_write(const std::string& path, const std::string& what, int error) {
  fail(path, "cannot write the file: " + what + " (" + std::strerror(error) + ")" +
                 (error == ENOSPC || error == EDQUOT ? "; free some disk space"
                  : error == EFBIG                   ? "; the file size limit was reached"
                                                     : "") +
                 "; the previous file, if any, is unchanged");
}

}  // namespace

namespace {

// The file a write to `path` replaces (a symbolic link's target) and its folder; fails for
// a folder, a non-regular file or a missing folder.
std::pair<std::filesystem::path, std::filesystem::path> output_target(const std::string& path) {
  namespace fs = std::filesystem;
  if (path.empty()) fail("(empty path)", "no output file name");
  std::error_code ec;
  fs::path target(path);
  // Writing through a symbolic link replaces the file it points to, not the link.
  if (fs::is_symlink(target, ec)) {
    const fs::path resolved = fs::weakly_canonical(target, ec);
    if (!ec) target = resolved;
  }
  const fs::file_status status = fs::status(target, ec);
  if (fs::is_directory(status)) fail(path, "cannot write the file: the path is a folder");
  if (fs::exists(status) && !fs::is_regular_file(status))
    fail(path, "cannot write the file: the path is not a regular file");
  fs::path folder = target.parent_path();
  if (folder.empty()) folder = ".";
  if (!fs::is_directory(folder, ec)) {
    fail(path, "cannot write the file: the folder " + folder.string() + " does not exist");
  }
  return {target, folder};
}

std::string temp_name(const std::filesystem::path& target, const std::filesystem::path& folder) {
  static std::atomic<unsigned> counter{0};
  const std::string temp = (folder / ("." + target.filename().string() + ".tmp-" +
                                      std::to_string(::getpid()) + "-" +
                                      std::to_string(counter++)))
                               .string();
  return temp;
}

}  // namespace

void check_writable(const std::string& path) {
  const auto [target, folder] = output_target(path);
  const std::string temp = temp_name(target, folder);
  const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
  if (fd < 0) fail_write(path, "cannot create a file in " + folder.string(), errno);
  ::close(fd);
  ::unlink(temp.c_str());
}

void write_file_atomically(const std::string& path, std::string_view data) {
  const auto [target, folder] = output_target(path);
  const std::string temp = temp_name(target, folder);
  const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
  if (fd < 0) fail_write(path, "cannot create a file in " + folder.string(), errno);
  PendingFile file(fd, temp);
  // An existing file keeps its permissions.
  struct stat old_status {};
  if (::stat(target.c_str(), &old_status) == 0) ::fchmod(fd, old_status.st_mode & 07777);
  const char* p = data.data();
  size_t left = data.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail_write(path, "write failed", errno);
    }
    p += n;
    left -= static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0) fail_write(path, "flushing to disk failed", errno);
  if (!file.close()) fail_write(path, "closing failed", errno);
  if (::rename(temp.c_str(), target.c_str()) != 0) fail_write(path, "renaming into place failed", errno);
  file.keep();
  // The rename itself reaches the disk with the folder's entry.
  const int dir = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir >= 0) {
    ::fsync(dir);
    ::close(dir);
  }
}

}  // namespace head_recon
