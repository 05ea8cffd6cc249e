// SurfaceMap file I/O: the cloud as PCD/PLY with per-point ray origins, the octree as .bt.
#include <fcntl.h>
#include <pcl/PCLPointCloud2.h>
#include <pcl/common/io.h>
#include <pcl/console/print.h>
#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/register_point_struct.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iomanip>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>

#include "surface_map_impl.hpp"
#include "surfmap/geometry/temp_names.hpp"
#include "surfmap/geometry/text_formats.hpp"

namespace surfmap::mapping {
namespace {

// Debian's liboctomap is built with its debug messages on: writing a tree prints "Writing N
// nodes ... done." to stderr, which would break surfmap's one-line-per-problem output. The
// library has no switch for it, so stderr is pointed at /dev/null for the call.
class QuietStderr {
 public:
  QuietStderr() : saved_(::dup(STDERR_FILENO)) {
    std::fflush(stderr);
    const int null = ::open("/dev/null", O_WRONLY);
    if (null >= 0) {
      ::dup2(null, STDERR_FILENO);
      ::close(null);
    }
  }
  ~QuietStderr() {
    std::fflush(stderr);
    if (saved_ >= 0) {
      ::dup2(saved_, STDERR_FILENO);
      ::close(saved_);
    }
  }
  QuietStderr(const QuietStderr&) = delete;
  QuietStderr& operator=(const QuietStderr&) = delete;

 private:
  int saved_;
};

}  // namespace
}  // namespace surfmap::mapping

namespace surfmap::mapping::io_detail {

// pcl::PointNormal plus the ray origin. Field names x y z normal_x normal_y normal_z are the ones
// CloudCompare and MeshLab recognise (PCL writes the normals as nx ny nz in PLY); the origin is
// an extra scalar field they carry along.
struct EIGEN_ALIGN16 MapPoint {
  PCL_ADD_POINT4D;
  PCL_ADD_NORMAL4D;
  float curvature;
  float origin_x;
  float origin_y;
  float origin_z;
  PCL_MAKE_ALIGNED_OPERATOR_NEW
};

}  // namespace surfmap::mapping::io_detail

POINT_CLOUD_REGISTER_POINT_STRUCT(
    surfmap::mapping::io_detail::MapPoint,
    (float, x, x)(float, y, y)(float, z, z)(float, normal_x, normal_x)(float, normal_y, normal_y)(
        float, normal_z, normal_z)(float, curvature, curvature)(float, origin_x, origin_x)(
        float, origin_y, origin_y)(float, origin_z, origin_z))

namespace surfmap::mapping {
namespace {

using io_detail::MapPoint;

[[noreturn]] void fail(const std::string& path, const std::string& why) {
  throw std::runtime_error(path + ": " + why);
}

std::string lowerExtension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  return ext;
}

// Writes through `path`.tmp and a rename, so a reader (or a crash) never leaves half a file
// under the real name. `write` returns false or throws on failure.
void writeAtomically(const std::string& path,
                     const std::function<bool(const std::string&)>& write) {
  const std::string tmp = tempBeside(path);
  bool ok = false;
  std::string why = "could not be written";
  try {
    ok = write(tmp);
  } catch (const std::exception& e) {
    why = std::string("could not be written: ") + e.what();
  }
  std::error_code ec;
  if (ok) std::filesystem::rename(tmp, path, ec);
  if (!ok || ec) {
    std::filesystem::remove(tmp, ec);
    fail(path, ok ? "could not be renamed from " + tmp : why);
  }
}

pcl::PointCloud<MapPoint> toCloud(const SurfaceMap::Impl& m) {
  pcl::PointCloud<MapPoint> cloud;
  cloud.resize(m.cloud->size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    MapPoint& q = cloud[i];
    const pcl::PointXYZ& p = (*m.cloud)[i];
    const pcl::Normal n = m.normalAt(i);
    q.x = p.x;
    q.y = p.y;
    q.z = p.z;
    q.normal_x = n.normal_x;
    q.normal_y = n.normal_y;
    q.normal_z = n.normal_z;
    q.curvature = n.curvature;
    q.origin_x = m.origins[i].x();
    q.origin_y = m.origins[i].y();
    q.origin_z = m.origins[i].z();
  }
  // NaN normals (points not yet estimated) make the cloud non-dense.
  cloud.is_dense = false;
  return cloud;
}

void requireExists(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) fail(path, "is a folder, not a point file");
  if (!std::filesystem::is_regular_file(path, ec)) fail(path, "no such file");
}

// PCL's readers trust the header's point count and allocate for it before reading a byte (a
// 4-row PCD declaring 4e8 points took 4 GB and went on), so the header is read here first: the
// data must have room for the declared points at their smallest (binary: the points' bytes; text:
// two characters a value, a digit and a separator), and a text PCD's rows are checked (below).
// "" when all is well or the header is not one this reads (PCL then judges the file); else what
// is wrong. Compressed PCD data are not judged.
std::string pointFileProblem(const std::string& path, const std::string& ext) {
  std::ifstream in(path, std::ios::binary);
  std::uintmax_t header_bytes = 0;
  double needed = 0.0, declared = 0.0;
  std::string line;
  bool text = false;  // the data are text
  // A negative or fractional count: PCL allocated for it as for a huge one (std::bad_alloc).
  const auto badCount = [](const std::string& header_line) {
    return "its header's '" + header_line.substr(0, header_line.find_last_not_of("\r ") + 1) +
           "' gives no count of 0 or more: the header is corrupt";
  };
  // Data beyond what the header declares (a count written too low) were read as far as the count
  // and the rest dropped without a word: refused, where the count can be told exactly (no list
  // property: each item a row of text, or a fixed number of bytes).
  bool exact = true;
  double items = 0.0, point_bytes = 0.0;
  if (ext == ".ply") {
    bool ascii = false, ended = false;
    double count = 0.0, per_item = 0.0;
    bool vertex = false;
    const auto close = [&] {
      needed += count * per_item;
      items += count;
      if (vertex) point_bytes = per_item;
    };
    while (header_bytes < (1u << 16) && std::getline(in, line)) {
      header_bytes += line.size() + 1;
      std::istringstream words(line);
      std::string word, a, b;
      words >> word;
      if (word == "format") {
        words >> a;
        ascii = a == "ascii";
      } else if (word == "element") {
        close();
        if (!(words >> a >> count) || !(count >= 0.0) || count != std::floor(count))
          return badCount(line);
        per_item = 0.0;
        vertex = a == "vertex";
        if (vertex) declared = count;
      } else if (word == "property") {
        words >> a;
        exact = exact && a != "list";
        // A list: at least its count. A value: its bytes, or two characters as text.
        const int size = plyTypeSize(a == "list" ? (words >> b, b) : a);
        per_item += ascii ? 2.0 : size;
      } else if (word == "end_header") {
        close();
        ended = true;
        break;
      }
    }
    if (!ended) return "";
    text = ascii;
    if (ascii && items <= 1e9) {
      // As for a PCD: PCL reads a cell that is not a number as nan (a point's coordinates are
      // then a placeholder's), so every cell of the data must be one.
      long rows = 0;
      for (std::string row; std::getline(in, row);) {
        if (row.find_first_not_of(" \t\r") == std::string::npos) continue;
        ++rows;
        std::istringstream cells(row);
        for (std::string cell; cells >> cell;) {
          double v = 0.0;
          if (!parseDecimal(cell, v))
            return "row " + std::to_string(rows) + " of the data: '" + cell + "' is not a number";
        }
      }
      if (exact && static_cast<double>(rows) > items)
        return "its data hold " + std::to_string(rows) + " rows, more than the " +
               std::to_string(static_cast<long long>(items)) +
               " its header declares: the header's count is wrong, and the rest would be dropped";
    }
  } else if (ext == ".pcd") {
    std::vector<int> sizes, counts;
    double width = -1.0, height = -1.0;
    bool ended = false, ascii = false, compressed = false;
    while (header_bytes < (1u << 16) && std::getline(in, line)) {
      header_bytes += line.size() + 1;
      std::istringstream words(line);
      std::string word;
      words >> word;
      if (word == "SIZE" || word == "COUNT")
        for (int v = 0; words >> v;) (word == "SIZE" ? sizes : counts).push_back(v);
      else if (word == "WIDTH")
        words >> width;
      else if (word == "HEIGHT")
        words >> height;
      else if (word == "POINTS") {
        if (!(words >> declared) || !(declared >= 0.0) || declared != std::floor(declared))
          return badCount(line);
      } else if (word == "DATA") {
        words >> word;
        compressed = word == "binary_compressed";
        ascii = word == "ascii";
        ended = true;
        break;
      }
    }
    if (!ended || !(declared >= 0.0)) return "";
    // PCL refuses a header whose grid is not its count as "no valid header": the numbers said.
    if (width >= 0.0 && height >= 0.0 && width * height != declared) {
      std::ostringstream m;
      m << "its header's WIDTH " << std::fixed << std::setprecision(0) << width << " x HEIGHT "
        << height << " make " << width * height << " points, and its POINTS " << declared
        << ": the header is inconsistent";
      return m.str();
    }
    double per_point = 0.0;
    int values = 0;
    for (std::size_t i = 0; i < sizes.size(); ++i) {
      const int c = i < counts.size() ? counts[i] : 1;
      per_point += ascii ? 2.0 * c : static_cast<double>(sizes[i]) * c;
      values += c;
    }
    needed = declared * per_point;
    point_bytes = per_point;
    text = ascii;
    // Compressed data: two 32-bit sizes (compressed, uncompressed), then the LZF block. PCL
    // trusts the header's count beside them: a count edited up read past the block (a crash,
    // or 24 GB allocated), one edited down scrambled the fields (each field's column is laid
    // out for the count). The uncompressed size must be the declared points' bytes exactly,
    // and the block must lie within the file.
    if (compressed) {
      std::uint32_t sizes_word[2] = {0, 0};
      in.read(reinterpret_cast<char*>(sizes_word), sizeof sizes_word);
      if (in.gcount() != static_cast<std::streamsize>(sizeof sizes_word))
        return "its compressed data end before their sizes: truncated or corrupt";
      std::error_code size_ec;
      const std::uintmax_t file = std::filesystem::file_size(path, size_ec);
      if (!size_ec && header_bytes + 8 + static_cast<std::uintmax_t>(sizes_word[0]) > file)
        return "its compressed block of " + std::to_string(sizes_word[0]) +
               " bytes runs past the file's end: truncated or corrupt";
      if (static_cast<double>(sizes_word[1]) != needed) {
        std::ostringstream m;
        m << "its header declares " << std::fixed << std::setprecision(0) << declared << " points ("
          << needed << " bytes), and its compressed data hold " << sizes_word[1]
          << " bytes: the header's count is wrong, or the file is corrupt";
        return m.str();
      }
      return "";
    }
    if (ascii && needed <= 1e9) {
      // PCL reads a cell that is not a number as 0 and a short row as what it has: a corrupt
      // text file loaded as other points. Each row must hold its fields' values, as numbers
      // (nan included: a point's normal may be unknown).
      long row = 0;
      // PCL reads the declared rows and no further: what follows them is not judged.
      while (static_cast<double>(row) < declared && std::getline(in, line)) {
        std::istringstream cells(line);
        int n = 0;
        for (std::string cell; cells >> cell; ++n) {
          double v = 0.0;
          if (!parseDecimal(cell, v))
            return "row " + std::to_string(row + 1) + " of the data: '" + cell +
                   "' is not a number";
        }
        if (n == 0) continue;
        if (n != values)
          return "row " + std::to_string(row + 1) + " of the data holds " + std::to_string(n) +
                 " values where its header's fields make " + std::to_string(values);
        ++row;
      }
      if (static_cast<double>(row) != declared)
        return "its header declares " + std::to_string(static_cast<long long>(declared)) +
               " points and the data hold " + std::to_string(row) + ": truncated or corrupt";
      long more = 0;  // rows of data after them; a comment is none
      while (std::getline(in, line)) {
        const std::size_t at = line.find_first_not_of(" \t\r");
        if (at != std::string::npos && line[at] != '#') ++more;
      }
      if (more > 0)
        return "its data hold " + std::to_string(row + more) + " rows, more than the " +
               std::to_string(row) +
               " points its header declares: the header's count is wrong, and the rest would be "
               "dropped";
      return "";
    }
  }
  // As text the last value needs no separator after it.
  if (text && needed > 0.0) needed -= 1.0;
  std::error_code ec;
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec) return "";
  const double data = static_cast<double>(size - std::min(size, header_bytes));
  // Binary PLY: a whole point's bytes or more past the declared data. A binary PCD may have a
  // page of zeros more (PCL's PCLPointCloud2 writer pads its file to one): past a page, or
  // anything but zeros, is data the count leaves out (a count edited from 801 to 400 dropped
  // 16 KB of points).
  if (ext == ".pcd" && !text && point_bytes > 0.0 && data >= needed + point_bytes) {
    bool zeros = data - needed <= 4096.0;
    if (zeros) {
      std::ifstream tail(path, std::ios::binary);
      tail.seekg(static_cast<std::streamoff>(header_bytes + static_cast<std::uintmax_t>(needed)));
      for (int c; zeros && (c = tail.get()) != EOF;) zeros = c == 0;
    }
    if (!zeros) {
      std::ostringstream m;
      m << "its data hold " << std::fixed << std::setprecision(0) << data << " bytes, room for "
        << std::floor((data - needed) / point_bytes) << " points more than the header's "
        << declared << ": the header's count is wrong, and the rest would be dropped";
      return m.str();
    }
  }
  if (ext == ".ply" && !text && exact && point_bytes > 0.0 && data >= needed + point_bytes) {
    std::ostringstream m;
    m << "its data hold " << std::fixed << std::setprecision(0) << data << " bytes, room for "
      << std::floor((data - needed) / point_bytes) << " points more than the header's " << declared
      << ": the header's count is wrong, and the rest would be dropped";
    return m.str();
  }
  if (!(needed > data)) return "";
  std::ostringstream m;
  m << "its header declares " << std::fixed << std::setprecision(0) << declared
    << " points, more than its " << size << " bytes can hold: truncated or corrupt";
  return m.str();
}

// The fields surfmap reads as 32-bit floats, as a blob of the file gives them: 64-bit ones (what
// CloudCompare and Open3D write) narrowed to 32 bits, since pcl::fromPCLPointCloud2 leaves a
// field of another type unread (every point at 0, silently). Any other type is refused by name.
void narrowToFloat(const std::string& path, pcl::PCLPointCloud2& blob) {
  static const char* const kRead[] = {"x",        "y",         "z",        "normal_x", "normal_y",
                                      "normal_z", "curvature", "origin_x", "origin_y", "origin_z"};
  bool any = false;
  for (const pcl::PCLPointField& f : blob.fields) {
    if (std::find_if(std::begin(kRead), std::end(kRead),
                     [&](const char* n) { return f.name == n; }) == std::end(kRead))
      continue;
    if (f.count != 1)
      fail(path, "field '" + f.name + "' holds " + std::to_string(f.count) + " values a point");
    if (f.datatype == pcl::PCLPointField::FLOAT64)
      any = true;
    else if (f.datatype != pcl::PCLPointField::FLOAT32)
      fail(path, "field '" + f.name + "' is not a float or a double (PCL type " +
                     std::to_string(static_cast<int>(f.datatype)) + "): surfmap reads those");
  }
  if (!any) return;
  pcl::PCLPointCloud2 narrow;
  narrow.header = blob.header;
  narrow.height = blob.height;
  narrow.width = blob.width;
  narrow.is_bigendian = blob.is_bigendian;
  narrow.is_dense = blob.is_dense;
  std::uint32_t offset = 0;
  for (pcl::PCLPointField f : blob.fields) {
    if (f.datatype == pcl::PCLPointField::FLOAT64) f.datatype = pcl::PCLPointField::FLOAT32;
    f.offset = offset;
    offset += static_cast<std::uint32_t>(pcl::getFieldSize(f.datatype)) * f.count;
    narrow.fields.push_back(f);
  }
  narrow.point_step = offset;
  narrow.row_step = narrow.point_step * narrow.width;
  const std::size_t points = static_cast<std::size_t>(blob.width) * blob.height;
  narrow.data.resize(points * narrow.point_step);
  for (std::size_t i = 0; i < points; ++i) {
    const std::uint8_t* from = blob.data.data() + i * blob.point_step;
    std::uint8_t* to = narrow.data.data() + i * narrow.point_step;
    for (std::size_t k = 0; k < blob.fields.size(); ++k) {
      const pcl::PCLPointField& a = blob.fields[k];
      const pcl::PCLPointField& b = narrow.fields[k];
      if (a.datatype == pcl::PCLPointField::FLOAT64) {
        for (std::uint32_t c = 0; c < a.count; ++c) {
          double v = 0.0;
          std::memcpy(&v, from + a.offset + 8 * c, 8);
          // Beyond float's range (a cast there is undefined): inf, refused below as not finite.
          constexpr float kInf = std::numeric_limits<float>::infinity();
          const float f = std::abs(v) > std::numeric_limits<float>::max() ? (v > 0 ? kInf : -kInf)
                                                                          : static_cast<float>(v);
          std::memcpy(to + b.offset + 4 * c, &f, 4);
        }
      } else {
        std::memcpy(to + b.offset, from + a.offset, pcl::getFieldSize(a.datatype) * a.count);
      }
    }
  }
  blob = std::move(narrow);
}

void loadPoints(const std::string& path, SurfaceMap::Impl& m,
                const SurfaceMap::LoadOptions& options) {
  requireExists(path);
  const std::string ext = lowerExtension(path);
  if (const std::string why = pointFileProblem(path, ext); !why.empty()) fail(path, why);
  pcl::PCLPointCloud2 blob;
  int rc = -1;
  try {
    if (ext == ".pcd") {
      // PCL 1.13 dereferences the first field while reading a PCD without FIELDS (fixed upstream
      // in PCL PR #5855): check the header first.
      pcl::PCDReader reader;
      pcl::PCLPointCloud2 header;
      if (reader.readHeader(path, header) < 0 || header.fields.empty())
        fail(path, "not a readable .pcd file (no valid header)");
      rc = reader.read(path, blob);
    } else if (ext == ".ply") {
      rc = pcl::io::loadPLYFile(path, blob);
    } else {
      fail(path, "unknown point file extension '" + ext + "' (expected .pcd or .ply)");
    }
  } catch (const pcl::PCLException& e) {
    fail(path, std::string("not a readable ") + ext + " file: " + e.what());
  }
  if (rc < 0) fail(path, "not a readable " + ext + " file");
  // Normals named nx ny nz (as PLY names them, and some PCD writers too) are read as normals:
  // a PCD so named loaded without them, and reconstruct then said it had "no point with a normal".
  if (pcl::getFieldIndex(blob, "normal_x") < 0 && pcl::getFieldIndex(blob, "nx") >= 0 &&
      pcl::getFieldIndex(blob, "ny") >= 0 && pcl::getFieldIndex(blob, "nz") >= 0)
    for (pcl::PCLPointField& f : blob.fields)
      if (f.name == "nx" || f.name == "ny" || f.name == "nz") f.name = "normal_" + f.name.substr(1);
  const bool has_normals = pcl::getFieldIndex(blob, "normal_x") >= 0 &&
                           pcl::getFieldIndex(blob, "normal_y") >= 0 &&
                           pcl::getFieldIndex(blob, "normal_z") >= 0;
  const bool has_origins = pcl::getFieldIndex(blob, "origin_x") >= 0 &&
                           pcl::getFieldIndex(blob, "origin_y") >= 0 &&
                           pcl::getFieldIndex(blob, "origin_z") >= 0;
  for (const char* field : {"x", "y", "z"})
    if (pcl::getFieldIndex(blob, field) < 0)
      fail(path, std::string("no '") + field + "' field: not a point cloud");
  const bool stand_in_origins = options.origins_optional && !has_origins;
  if (stand_in_origins && !has_normals)
    fail(path,
         "has neither normals (nx ny nz, or normal_x normal_y normal_z) nor ray origins "
         "(origin_x origin_y origin_z): nothing orients a surface through its points (estimate "
         "normals first, e.g. in CloudCompare or MeshLab)");
  if (!stand_in_origins)
    for (const char* field : {"origin_x", "origin_y", "origin_z"})
      if (pcl::getFieldIndex(blob, field) < 0)
        fail(path, std::string("no '") + field +
                       "' field: not a surfmap cloud (a session's map needs each point's ray)");
  narrowToFloat(path, blob);
  pcl::PointCloud<MapPoint> cloud;
  pcl::fromPCLPointCloud2(blob, cloud);
  const bool has_curvature = pcl::getFieldIndex(blob, "curvature") >= 0;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  long skipped = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const MapPoint& q = cloud[i];
    Eigen::Vector3f origin = q.getVector3fMap();
    if (stand_in_origins) {
      if (q.getVector3fMap().array().isNaN().any()) {
        ++skipped;  // an organised cloud's placeholder: no point there
        continue;
      }
      const Eigen::Vector3f n(q.normal_x, q.normal_y, q.normal_z);
      if (n.allFinite() && n.norm() > 0.0f) origin += 0.1f * n.normalized();
    } else {
      origin = Eigen::Vector3f(q.origin_x, q.origin_y, q.origin_z);
    }
    if (stand_in_origins && !q.getVector3fMap().allFinite())
      fail(path,
           "point " + std::to_string(i) +
               " is infinite (a coordinate beyond the map's 32-bit floats): not a placeholder, "
               "which is nan");
    if (!q.getVector3fMap().allFinite() || !origin.allFinite())
      fail(path, "point " + std::to_string(i) +
                     " or its origin is not finite (a run's cloud holds measured points only; "
                     "leave out the origin fields to read it as a cloud from elsewhere, whose "
                     "nan points are placeholders)");
    // The cloud keeps 32-bit floats, a millimetre apart 8 km out: beyond 10 km a point is not
    // what was measured, and far enough out (1e8 m) it overflows the neighbour index's depth
    // (PCL asserts: the process aborts). insert() keeps a map within +-2^15 voxels of the origin.
    constexpr float kFarthest = 1e4f;
    if (!(q.getVector3fMap().cwiseAbs().maxCoeff() <= kFarthest &&
          origin.cwiseAbs().maxCoeff() <= kFarthest)) {
      std::ostringstream why;
      why << "point " << i << " at (" << q.x << ", " << q.y << ", " << q.z
          << ") or its origin lies more than 10 km from the origin, where the cloud's 32-bit "
             "floats are a millimetre apart or more: move the cloud nearer the origin";
      fail(path, why.str());
    }
    // A file without normals (or curvature) loads as "not yet estimated".
    const pcl::Normal n(has_normals ? q.normal_x : nan, has_normals ? q.normal_y : nan,
                        has_normals ? q.normal_z : nan, has_curvature ? q.curvature : nan);
    m.addPoint(pcl::PointXYZ(q.x, q.y, q.z), origin, n, -std::numeric_limits<double>::infinity());
  }
  m.stats.inserted += static_cast<long>(cloud.size()) - skipped;
  m.stats.refused_nonfinite += skipped;
}

// A length as a user writes it: 0.002, not 0.002000.
std::string shortNumber(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

// What OctoMap's .bt reader would take wrong, before it reads: "" when the tree is whole. Its
// reader recurses once a level and trusts the data: a corrupt tree of 100000 inner levels
// overflowed the stack (a crash no handler can clean up after), trees deeper than the 16 levels
// an OcTree has were taken and written back, and bytes after the tree were ignored. The tree is
// walked here without recursion: each node is two bytes, two bits a child (11: a child with
// children, read next, depth first). A full OcTree (.ot) is named as such.
std::string octreeProblem(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  if (!std::getline(in, line)) return "";
  if (line.rfind("# Octomap OcTree file", 0) == 0)
    return "a full OcTree file (.ot), which surfmap does not read: save the map as a binary "
           ".bt (octomap's convert_octree, or OcTree::writeBinary)";
  if (line.rfind("# Octomap OcTree binary file", 0) != 0) return "";  // OctoMap says why
  // The header's lines up to "data".
  while (std::getline(in, line) && line != "data")
    if (in.tellg() > (1 << 16)) return "";
  if (line != "data") return "";
  const std::string data((std::istreambuf_iterator<char>(in)), {});
  if (data.empty()) return "";               // an empty tree: no root written
  constexpr int kDepth = 16;                 // an OcTree's levels below its root
  std::vector<std::pair<int, int>> pending;  // (inner children still to read, their depth)
  std::size_t at = 0;
  int depth = 0;
  while (true) {
    if (at + 2 > data.size())
      return "its tree ends inside node data at byte " + std::to_string(at) +
             ": truncated or corrupt";
    int inner = 0, children = 0;
    for (int b = 0; b < 2; ++b) {
      const auto bits = static_cast<unsigned char>(data[at + b]);
      for (int i = 0; i < 4; ++i) {
        const int pair = (bits >> (2 * i)) & 3;
        children += pair != 0;
        inner += pair == 3;
      }
    }
    at += 2;
    if (children > 0 && depth >= kDepth)
      return "its tree is deeper than an OcTree's " + std::to_string(kDepth) + " levels: corrupt";
    if (inner > 0) pending.emplace_back(inner, depth + 1);
    // The next node to read: the next inner child of the deepest node that has one left.
    while (!pending.empty() && pending.back().first == 0) pending.pop_back();
    if (pending.empty()) break;
    --pending.back().first;
    depth = pending.back().second;
  }
  if (at != data.size())
    return "it holds " + std::to_string(data.size() - at) +
           " bytes after its tree: corrupt, or another file appended";
  return "";
}

void loadOctree(const std::string& path, SurfaceMap::Impl& m) {
  requireExists(path);
  if (const std::string why = octreeProblem(path); !why.empty()) fail(path, why);
  bool ok = false;
  {
    const QuietStderr quiet;
    ok = m.tree.readBinary(path);
  }
  if (!ok) fail(path, "not a readable OctoMap binary (.bt) file");
  if (std::abs(m.tree.getResolution() - m.config.resolution_m) > 1e-9)
    fail(path, "its voxels are " + shortNumber(m.tree.getResolution()) + " m, this map's " +
                   shortNumber(m.config.resolution_m) + " m (map.resolution_m=" +
                   shortNumber(m.tree.getResolution()) + " continues it)");
  m.tree.updateInnerOccupancy();
}

// PCL's PLY writer refuses a cloud without points; an empty map is still a valid PLY file.
bool writeEmptyPly(const std::string& path, const pcl::PCLPointCloud2& blob) {
  std::ofstream out(path, std::ios::binary);
  out << "ply\nformat binary_little_endian 1.0\ncomment surfmap SurfaceMap\nelement vertex 0\n";
  for (const pcl::PCLPointField& field : blob.fields) {
    // The names PCL's writer uses for a non-empty cloud.
    std::string name = field.name;
    if (name.rfind("normal_", 0) == 0) name = "n" + name.substr(7);
    out << "property float " << name << "\n";
  }
  out << "end_header\n";
  return static_cast<bool>(out.flush());
}

// A binary PLY of `blob`, atomically. No camera element: viewers choke on it (and a map's
// per-point origins carry the viewpoints).
void writePly(const std::string& path, const pcl::PCLPointCloud2& blob) {
  writeAtomically(path, [&](const std::string& tmp) {
    if (blob.data.empty()) return writeEmptyPly(tmp, blob);
    pcl::PLYWriter writer;
    return writer.write(tmp, blob, Eigen::Vector4f::Zero(), Eigen::Quaternionf::Identity(), true,
                        false) == 0;
  });
}

}  // namespace

void SurfaceMap::savePcd(const std::string& path) const {
  const pcl::PointCloud<MapPoint> cloud = toCloud(*impl_);
  writeAtomically(path, [&](const std::string& tmp) {
    // The typed writer packs the registered fields; the PCLPointCloud2 one would also write the
    // struct's alignment padding as "_" fields.
    pcl::PCDWriter writer;
    if (cloud.empty()) {  // the writer refuses an empty cloud (and says so on stderr)
      std::ofstream out(tmp, std::ios::binary);
      out << pcl::PCDWriter::generateHeader(cloud, 0) << "DATA binary\n";
      return static_cast<bool>(out.flush());
    }
    return writer.writeBinary(tmp, cloud) == 0;
  });
}

void SurfaceMap::savePly(const std::string& path) const {
  pcl::PCLPointCloud2 blob;
  pcl::toPCLPointCloud2(toCloud(*impl_), blob);
  writePly(path, blob);
}

void savePointsPly(const std::vector<Eigen::Vector3d>& points, const std::string& path) {
  pcl::PointCloud<pcl::PointXYZ> cloud;
  cloud.reserve(points.size());
  for (const Eigen::Vector3d& p : points)
    cloud.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()),
                       static_cast<float>(p.z()));
  pcl::PCLPointCloud2 blob;
  pcl::toPCLPointCloud2(cloud, blob);
  writePly(path, blob);
}

void SurfaceMap::saveOctree(const std::string& path) {
  integrate();
  // writeBinaryConst: writeBinary would first threshold the live map to maximum likelihood.
  writeAtomically(path, [&](const std::string& tmp) {
    const QuietStderr quiet;
    return impl_->tree.writeBinaryConst(tmp);
  });
}

SurfaceMap SurfaceMap::load(const std::string& points_path, const std::string& octree_path,
                            const SurfaceMapConfig& config) {
  return load(points_path, octree_path, config, LoadOptions{});
}

SurfaceMap SurfaceMap::load(const std::string& points_path, const std::string& octree_path,
                            const SurfaceMapConfig& config, const LoadOptions& options) {
  // Errors come back as one exception naming the file; PCL's own console lines would repeat
  // them in its words, several lines long.
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
  SurfaceMap map(config);
  if (!points_path.empty()) loadPoints(points_path, *map.impl_, options);
  if (!octree_path.empty()) loadOctree(octree_path, *map.impl_);
  return map;
}

}  // namespace surfmap::mapping
