// Mesh import/export through assimp. OFF is written here: assimp 5.2 reads OFF but has no exporter.
#include "surfmap/scene/mesh.hpp"

#include <CGAL/IO/PLY.h>
#include <CGAL/Polygon_mesh_processing/triangulate_hole.h>
#include <CGAL/Simple_cartesian.h>
#include <assimp/SceneCombiner.h>
#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <unistd.h>

#include <algorithm>
#include <assimp/DefaultLogger.hpp>
#include <assimp/Exporter.hpp>
#include <assimp/Importer.hpp>
#include <assimp/LogStream.hpp>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "surfmap/geometry/temp_names.hpp"
#include "surfmap/geometry/text_formats.hpp"

namespace surfmap::scene {
namespace {

namespace fs = std::filesystem;

struct Format {
  const char* extension;
  const char* assimp_id;
};
constexpr Format kFormats[] = {{".ply", "plyb"}, {".obj", "obj"},    {".stl", "stlb"},
                               {".glb", "glb2"}, {".gltf", "gltf2"}, {".off", "off"}};

std::string quoted(const std::string& path) { return "'" + path + "'"; }

// assimp error strings may span lines; the app reports every error on one line. Some quote the
// file from the fault on (its ASCII STL reader, 1283 characters of it): kept to what reads as a
// message.
std::string oneLine(std::string s) {
  std::replace(s.begin(), s.end(), '\n', ' ');
  std::replace(s.begin(), s.end(), '\r', ' ');
  while (!s.empty() && s.back() == ' ') s.pop_back();
  constexpr std::size_t kLongest = 200;
  if (s.size() > kLongest) s = s.substr(0, kLongest) + "...";
  return s;
}

// The file name's extension in lower case (".ply"), "" for none.
std::string extensionOf(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

// glTF's up is +y (glTF 2.0, "Coordinate System and Units"), surfmap's world +z, and assimp
// passes a glTF's points on as they are. So they are turned +90 deg about x as they are read (the
// file's up to +z) and back as they are written: a glTF from another tool stands in surfmap as it
// stands there, and one surfmap writes opens upright elsewhere.
bool isGltf(const std::string& path) {
  const std::string ext = extensionOf(path);
  return ext == ".gltf" || ext == ".glb";
}

const char* formatFor(const std::string& path) {
  const std::string ext = extensionOf(path);
  for (const Format& f : kFormats)
    if (ext == f.extension) return f.assimp_id;
  std::string list;
  for (const Format& f : kFormats) list += std::string(list.empty() ? "" : ", ") + f.extension;
  throw std::runtime_error("cannot write mesh " + quoted(path) + ": unknown extension '" + ext +
                           "' (supported: " + list + ")");
}

// STL stores one normal per facet, which assimp averages from the vertex normals: giving every
// face its own vertices carrying the face normal makes those facet normals exact.
std::unique_ptr<aiScene> toAiScene(const TriangleMesh& mesh, bool per_face_vertices) {
  // aiScene frees everything below it with delete / delete[], so it is allocated that way.
  auto scene = std::make_unique<aiScene>();
  scene->mNumMaterials = 1;
  scene->mMaterials = new aiMaterial*[1];
  scene->mMaterials[0] = new aiMaterial();  // the mesh names material 0
  auto* m = new aiMesh();
  scene->mNumMeshes = 1;
  scene->mMeshes = new aiMesh*[1];
  scene->mMeshes[0] = m;
  scene->mRootNode = new aiNode();
  scene->mRootNode->mNumMeshes = 1;
  scene->mRootNode->mMeshes = new unsigned int[1];
  scene->mRootNode->mMeshes[0] = 0;

  m->mPrimitiveTypes = aiPrimitiveType_TRIANGLE;
  m->mMaterialIndex = 0;
  const auto nf = static_cast<unsigned int>(mesh.faces.size());
  m->mNumVertices = per_face_vertices ? 3 * nf : static_cast<unsigned int>(mesh.vertices.size());
  m->mVertices = new aiVector3D[m->mNumVertices];
  if (per_face_vertices) m->mNormals = new aiVector3D[m->mNumVertices];
  if (!per_face_vertices)
    for (unsigned int i = 0; i < m->mNumVertices; ++i) {
      const Eigen::Vector3d& v = mesh.vertices[i];
      m->mVertices[i] = aiVector3D(ai_real(v.x()), ai_real(v.y()), ai_real(v.z()));
    }
  m->mFaces = new aiFace[nf];
  m->mNumFaces = nf;
  for (unsigned int f = 0; f < nf; ++f) {
    aiFace& face = m->mFaces[f];
    face.mNumIndices = 3;
    face.mIndices = new unsigned int[3];
    const Eigen::Vector3i& idx = mesh.faces[f];
    const Eigen::Vector3d n = (mesh.vertices[idx[1]] - mesh.vertices[idx[0]])
                                  .cross(mesh.vertices[idx[2]] - mesh.vertices[idx[0]])
                                  .normalized();
    for (int k = 0; k < 3; ++k) {
      if (!per_face_vertices) {
        face.mIndices[k] = static_cast<unsigned int>(idx[k]);
        continue;
      }
      const unsigned int vi = 3 * f + static_cast<unsigned int>(k);
      const Eigen::Vector3d& v = mesh.vertices[idx[k]];
      m->mVertices[vi] = aiVector3D(ai_real(v.x()), ai_real(v.y()), ai_real(v.z()));
      m->mNormals[vi] = aiVector3D(ai_real(n.x()), ai_real(n.y()), ai_real(n.z()));
      face.mIndices[k] = vi;
    }
  }
  return scene;
}

// Writes the bytes to `file`, checking every write, the flush and the close; throws the cause
// (errno's text) on a failure. Written here because assimp's own file writer ignores failed
// writes: on a full disk Exporter::Export returned AI_SUCCESS for a truncated PLY, OBJ or STL.
void writeChecked(const fs::path& file, const void* data, std::size_t size) {
  int err = 0;  // the first failure's errno, or -1 where the failing call set none
  const auto check = [&err](bool ok) {
    if (!ok && err == 0) err = errno != 0 ? errno : -1;
    errno = 0;
  };
  errno = 0;
  std::FILE* out = std::fopen(file.c_str(), "wb");
  check(out != nullptr);
  if (out) {
    check(size == 0 || std::fwrite(data, 1, size, out) == size);
    check(err != 0 || std::fflush(out) == 0);
    check(std::fclose(out) == 0);  // the last buffered bytes may fail only here
  }
  if (err != 0) throw std::runtime_error(err > 0 ? std::strerror(err) : "write failed");
}

void writeOff(const TriangleMesh& mesh, const fs::path& file) {
  std::ostringstream out;
  out.precision(std::numeric_limits<double>::max_digits10);
  out << "OFF\n" << mesh.vertices.size() << ' ' << mesh.faces.size() << " 0\n";
  for (const Eigen::Vector3d& v : mesh.vertices)
    out << v.x() << ' ' << v.y() << ' ' << v.z() << '\n';
  for (const Eigen::Vector3i& f : mesh.faces)
    out << "3 " << f[0] << ' ' << f[1] << ' ' << f[2] << '\n';
  const std::string text = out.str();
  writeChecked(file, text.data(), text.size());
}

// assimp 5.2 drops a '\n' right after a binary PLY header (assimp issue #5341), misreading the
// whole file. The first data byte is the lowest byte of vertex 0's x as a float, so when that is
// '\n' another vertex takes its place: the same mesh, only two vertices renumbered. surfmap reads
// such a file right either way (assimpMisreadsPly); this keeps its files readable by other tools
// built on assimp 5.2, where some vertex's x allows it (a 1 cm box's are all +-0.005 m: none).
bool plyMisread(const TriangleMesh& mesh, std::size_t v) {
  const float x = static_cast<float>(mesh.vertices[v].x());
  unsigned char first = 0;
  std::memcpy(&first, &x, 1);  // assimp writes the floats in host byte order
  return first == '\n';
}

TriangleMesh plySafe(const TriangleMesh& mesh) {
  TriangleMesh out = mesh;
  std::size_t k = 1;
  while (k < mesh.vertices.size() && plyMisread(mesh, k)) ++k;
  if (k == mesh.vertices.size()) return out;
  std::swap(out.vertices[0], out.vertices[k]);
  const int ki = static_cast<int>(k);
  for (Eigen::Vector3i& f : out.faces)
    for (int j = 0; j < 3; ++j) f[j] = f[j] == 0 ? ki : f[j] == ki ? 0 : f[j];
  return out;
}

// Exports to memory and writes the file (and the side files OBJ and glTF name from it: .mtl,
// .bin) into `folder` with checked writes. The blob's base name is the file's own name, so the
// bytes, the names of the side files included, are those Exporter::Export would write.
void exportWithAssimp(const TriangleMesh& mesh, const char* id, const fs::path& folder,
                      const std::string& filename) {
  Assimp::Exporter exporter;
  Assimp::ExportProperties properties;
  properties.SetPropertyString(AI_CONFIG_EXPORT_BLOB_NAME, filename);
  const auto scene = toAiScene(mesh, std::string(id) == "stlb");
  const aiExportDataBlob* blob = exporter.ExportToBlob(scene.get(), id, 0u, &properties);
  if (!blob) throw std::runtime_error(oneLine(exporter.GetErrorString()));
  for (; blob; blob = blob->next) {
    const std::string name = blob->name.C_Str();
    // Each blob is named as the exporter would have opened it, beside the main file.
    if (name.empty() || name.find_first_of("/\\") != std::string::npos)
      throw std::runtime_error("assimp named an output file '" + name + "'");
    try {
      writeChecked(folder / name, blob->data, blob->size);
    } catch (const std::exception& e) {
      if (name == filename) throw;
      throw std::runtime_error(name + ": " + e.what());  // a side file: say which
    }
  }
}

void writeFile(const TriangleMesh& mesh, const char* id, const fs::path& file) {
  if (std::string(id) == "off") return writeOff(mesh, file);
  const fs::path folder = file.parent_path();
  const std::string name = file.filename().string();
  if (std::string(id) == "plyb" && plyMisread(mesh, 0))
    return exportWithAssimp(plySafe(mesh), id, folder, name);
  exportWithAssimp(mesh, id, folder, name);
}

// The importer's scene, to change between post-processing steps as the steps themselves do. It
// is allocated non-const; the importer hands it out as const only.
aiScene* ownScene(const Assimp::Importer& importer) {
  return const_cast<aiScene*>(importer.GetScene());
}

// Moves every node's transform into the positions of its meshes and leaves the nodes at identity,
// so that PreTransformVertices, which runs next, only merges the meshes. Left to it, the
// transforms within 1 % of identity (aiMatrix4x4::IsIdentity's epsilon) are dropped: a node 2 mm
// up or scaled by 1.005 read as if it were not moved. A mesh that several nodes place is copied
// for each further node; a mirroring transform reverses the winding so that faces keep facing
// out. Only positions are read from the scene, so normals and tangents are left as they are.
void applyNodeTransforms(aiScene* scene) {
  struct Instance {
    aiNode* node;
    unsigned int slot;  // in node->mMeshes
    aiMatrix4x4 world;
  };
  std::vector<Instance> instances;
  const auto collect = [&instances](const auto& self, aiNode* node,
                                    const aiMatrix4x4& parent) -> void {
    const aiMatrix4x4 world = parent * node->mTransformation;
    node->mTransformation = aiMatrix4x4();
    for (unsigned int i = 0; i < node->mNumMeshes; ++i) instances.push_back({node, i, world});
    for (unsigned int i = 0; i < node->mNumChildren; ++i) self(self, node->mChildren[i], world);
  };
  if (scene->mRootNode) collect(collect, scene->mRootNode, aiMatrix4x4());

  // Copies first, from meshes not transformed yet; each instance then owns its mesh.
  std::vector<aiMesh*> meshes(scene->mMeshes, scene->mMeshes + scene->mNumMeshes);
  std::vector<bool> placed(meshes.size(), false);
  for (const Instance& in : instances) {
    unsigned int& index = in.node->mMeshes[in.slot];
    if (!placed[index]) {
      placed[index] = true;
      continue;
    }
    aiMesh* copy = nullptr;
    Assimp::SceneCombiner::Copy(&copy, meshes[index]);
    index = static_cast<unsigned int>(meshes.size());
    meshes.push_back(copy);
  }
  if (meshes.size() > scene->mNumMeshes) {
    auto* array = new aiMesh*[meshes.size()];  // the scene deletes it with delete[]
    std::copy(meshes.begin(), meshes.end(), array);
    delete[] scene->mMeshes;
    scene->mMeshes = array;
    scene->mNumMeshes = static_cast<unsigned int>(meshes.size());
  }

  for (const Instance& in : instances) {
    if (in.world == aiMatrix4x4()) continue;  // exactly identity: the positions as read
    aiMesh* m = scene->mMeshes[in.node->mMeshes[in.slot]];
    for (unsigned int v = 0; v < m->mNumVertices; ++v) m->mVertices[v] = in.world * m->mVertices[v];
    if (in.world.Determinant() < 0)
      for (unsigned int f = 0; f < m->mNumFaces; ++f)
        std::reverse(m->mFaces[f].mIndices, m->mFaces[f].mIndices + m->mFaces[f].mNumIndices);
  }
}

// Whether assimp's OFF reader read the scene (it names the root node so), whatever the file's
// extension.
bool readAsOff(const aiScene* scene) {
  return scene->mRootNode && std::strcmp(scene->mRootNode->mName.C_Str(), "<OFFRoot>") == 0;
}

// Whether the file is an OFF: its first word, after comment lines, is "[ST][C][N][4][n]OFF".
bool offMagic(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string head(4096, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(in.gcount()));
  std::size_t at = head.rfind("\xEF\xBB\xBF", 0) == 0 ? 3 : 0;
  while (true) {
    at = head.find_first_not_of(" \t\r\n", at);
    if (at == std::string::npos || head[at] != '#') break;
    at = head.find('\n', at);
  }
  if (at == std::string::npos) return false;
  if (head.compare(at, 2, "ST") == 0) at += 2;
  for (const char prefix : {'C', 'N', '4', 'n'})
    if (at < head.size() && head[at] == prefix) ++at;
  return head.compare(at, 3, "OFF") == 0;
}

// assimp's OFF reader replaces a face's vertex index past the last vertex by the last vertex and
// reads a missing or non-numeric one as 0; it takes a comment line among the data for a vertex or
// a face (so the last face is lost) and skips a face of more than 9 vertices. All silently: a
// corrupt or merely commented file loads as a different mesh (its OBJ reader refuses the same
// faults), and only a message to assimp's logger, one for the whole process naming neither the
// index nor the line, says anything. So the data are read again here, as assimp 5.2 reads them
// (the header and its counts, one line per vertex, one per face), and the first such line is
// described; "" when there is none. (CGAL's OFF reader, tried instead, misread other valid files:
// a header without its edge count, concave faces split as fans, a byte order mark.)
std::string offIndexError(const std::string& path, bool require_magic = false) {
  std::ifstream in(path, std::ios::binary);
  if (require_magic && !offMagic(path)) return "";
  std::string text((std::istreambuf_iterator<char>(in)), {});
  // assimp drops a UTF-8 byte order mark too.
  if (text.rfind("\xEF\xBB\xBF", 0) == 0) text.erase(0, 3);
  const char* c = text.c_str();  // '\0'-terminated, as assimp's buffer is
  const auto space = [](char ch) { return ch == ' ' || ch == '\t'; };
  const auto lineEnd = [](char ch) { return ch == '\0' || ch == '\r' || ch == '\n' || ch == '\f'; };
  // Spaces, line ends and comment lines, between the header's tokens.
  const auto skipBlank = [&c, &space] {
    while (space(*c) || *c == '\r' || *c == '\n') ++c;
    while (*c == '#') {
      while (*c != '\0' && *c != '\r' && *c != '\n') ++c;
      while (space(*c) || *c == '\r' || *c == '\n') ++c;
    }
  };
  const auto number = [](const char*& p) {
    unsigned long long v = 0;
    for (; *p >= '0' && *p <= '9'; ++p) v = std::min(v * 10 + unsigned(*p - '0'), 1ull << 40);
    return v;
  };

  // "[ST][C][N][4][n]OFF", then the dimension after "n", the vertex, face and edge counts.
  skipBlank();
  if (c[0] == 'S' && c[1] == 'T') c += 2;
  for (const char prefix : {'C', 'N', '4'})
    if (*c == prefix) ++c;
  const bool dimension = *c == 'n';
  if (dimension) ++c;
  if (std::strncmp(c, "OFF", 3) == 0)
    c += 3;
  else if (require_magic)
    return "";
  skipBlank();
  if (dimension) {
    number(c);
    skipBlank();
  }
  const unsigned long long vertices = number(c);
  skipBlank();
  const unsigned long long faces = number(c);
  skipBlank();
  const unsigned long long edges = number(c);
  skipBlank();

  // Then one line per vertex and one per face. A line is at most 4096 characters (assimp's
  // buffer), the rest is read as the next one; empty lines are skipped.
  const auto nextLine = [&c, &lineEnd] {
    const char* begin = c;
    while (!lineEnd(*c) && c - begin < 4096) ++c;
    const std::pair<const char*, const char*> line{begin, c};
    while (*c != '\0' && lineEnd(*c)) ++c;
    return line;
  };
  const auto lineOf = [&text](const char* at) {
    return "OFF: line " + std::to_string(1 + std::count(text.c_str(), at, '\n')) + ": ";
  };
  const auto comment = [&space](const char* p) {
    while (space(*p)) ++p;
    return *p == '#';
  };
  // Lines the file does not have: assimp allocates for the counts first (3 GB for a 100-byte
  // file declaring 2e8 faces) and reads the missing ones as zeros.
  const auto cut = [&](unsigned long long found, unsigned long long declared, const char* what) {
    return "OFF: the header declares " + std::to_string(declared) + " " + what +
           ", the file ends after " + std::to_string(found) + ": truncated or corrupt";
  };
  unsigned long long read = 0;
  for (; read < vertices && *c != '\0'; ++read) {
    const auto [line, line_end] = nextLine();
    if (comment(line))
      return lineOf(line) +
             "a comment among the vertices, which the reader would take for one: remove it";
    if (std::all_of(line, line_end, space))
      return lineOf(line) +
             "a line of spaces among the vertices, which the reader would take for one: remove it";
  }
  if (read < vertices) return cut(read, vertices, "vertices");
  for (unsigned long long i = 0; i < faces; ++i) {
    if (*c == '\0') return cut(i, faces, "faces");
    const auto [begin, end] = nextLine();
    const auto where = [&lineOf, begin = begin] { return lineOf(begin); };
    if (comment(begin))
      return where() + "a comment among the faces, which the reader would take for one: remove it";
    const char* p = begin;
    while (space(*p)) ++p;
    // A line of spaces is a face to the reader, with no vertices: the last face is then lost.
    if (p == end)
      return where() +
             "a line of spaces among the faces, which the reader takes for one (and "
             "so drops the last face): remove it";
    const unsigned long long count = number(p);
    if (count > 9)
      return where() + "a face of " + std::to_string(count) +
             " vertices, more than the 9 the reader takes: split it, or convert the file to PLY "
             "or OBJ";
    if (count < 1) continue;  // assimp skips such a face
    for (unsigned long long k = 0; k < count; ++k) {
      while (p < end && space(*p)) ++p;
      if (p < end && *p == '-')
        return where() + "a face lists a negative vertex index (OFF counts them from 0)";
      const char* digits = p;
      const unsigned long long index = number(p);
      if (p == digits || p > end)
        return where() + "a face of " + std::to_string(count) + " vertices lists " +
               std::to_string(k) + " vertex indices";
      if (index >= vertices)
        return where() + "vertex index " + std::to_string(index) + " is out of range (" +
               std::to_string(vertices) + " vertices, 0 to " + std::to_string(vertices - 1) + ")";
    }
  }
  // More lines than the counts declare, and no edges declared that they could be: the reader
  // stops at the count and drops the rest (a box's 6 faces declared as 4: 2 lost, without a word).
  if (edges == 0) {
    while (*c != '\0') {
      const auto [begin, end] = nextLine();
      const char* p = begin;
      while (p < end && (space(*p) || *p == '\x1a')) ++p;  // and a DOS end-of-file byte
      if (p == end || *p == '#') continue;
      return lineOf(begin) + "a line after the " + std::to_string(faces) +
             " faces the header declares, which the reader would drop: correct the face count";
    }
  }
  return "";
}

// assimp's PLY reader trusts the header's element counts: a file cut short aborts the process in
// its triangulation (an assertion, exit 134), and a count far beyond the file allocates for it
// (22 GB for a 194-byte file declaring 2e9 vertices) before reading a byte. So the data are walked
// here first, element by element as the header lays them out (ASCII: a token a value, a list its
// count and then as many tokens; binary: the types' bytes, in the file's byte order), and a file
// that ends before the last declared element is described; "" when the data are all there, or
// when the header is one this walk does not understand (assimp then judges the file).
std::string plyTruncation(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char magic[3] = {};
  in.read(magic, 3);  // assimp takes "ply" or "PLY"; other files are not read on
  if (in.gcount() != 3 || std::tolower(magic[0]) != 'p' || std::tolower(magic[1]) != 'l' ||
      std::tolower(magic[2]) != 'y')
    return "";
  in.seekg(0);
  std::string text((std::istreambuf_iterator<char>(in)), {});
  // The header ends at the line that is "end_header" (a comment may name it too).
  std::size_t end_header = std::string::npos, data = 0;
  for (std::size_t line = 0; line < text.size();) {
    std::size_t next = text.find('\n', line);
    if (next == std::string::npos) return "";
    std::string_view words(text.data() + line, next - line);
    while (!words.empty() && (words.back() == '\r' || words.back() == ' ')) words.remove_suffix(1);
    if (words == "end_header") {
      end_header = line;
      data = next + 1;
      break;
    }
    line = next + 1;
  }
  if (end_header == std::string::npos) return "";
  struct Property {
    int size = 0;        // bytes of a scalar, or of each list item
    int count_size = 0;  // bytes of a list's count; 0 for a scalar
  };
  struct Element {
    std::string name;
    unsigned long long count = 0;
    std::vector<Property> properties;
  };
  std::vector<Element> elements;
  std::vector<std::string> face_lists;  // the names of the face element's list properties
  std::string format;
  std::istringstream header(text.substr(0, end_header));
  for (std::string line; std::getline(header, line);) {
    std::istringstream words(line);
    std::string keyword;
    words >> keyword;
    if (keyword == "format") {
      words >> format;
    } else if (keyword == "element") {
      Element e;
      long long count = 0;
      // assimp took a negative face count as none: a mesh read as a cloud of its vertices.
      if (!(words >> e.name >> count) || count < 0)
        return "its header's '" + line.substr(0, line.find_last_not_of("\r ") + 1) +
               "' gives no count of 0 or more: the header is corrupt";
      // assimp reads a strip as one triangle (20 triangles of a 22-vertex strip: one), silently.
      if (e.name == "tristrips" && count > 0)
        return "its triangles are strips (element tristrips), which are not read: write them as "
               "element face";
      e.count = static_cast<unsigned long long>(count);
      elements.push_back(e);
    } else if (keyword == "property") {
      if (elements.empty()) return "";
      std::string type;
      words >> type;
      Property prop;
      if (type == "list") {
        std::string count_type, item_type, name;
        words >> count_type >> item_type >> name;
        prop.count_size = plyTypeSize(count_type);
        prop.size = plyTypeSize(item_type);
        if (prop.count_size == 0) return "";
        if (elements.back().name == "face") face_lists.push_back(name);
      } else {
        prop.size = plyTypeSize(type);
      }
      if (prop.size == 0) return "";
      elements.back().properties.push_back(prop);
    }
  }
  // A face's vertices under another name are not read, and the mesh had "no faces" (a cloud's
  // empty face element has none to lose).
  const bool faces_declared = std::any_of(elements.begin(), elements.end(), [](const Element& e) {
    return e.name == "face" && e.count > 0;
  });
  if (faces_declared && !face_lists.empty() &&
      std::none_of(face_lists.begin(), face_lists.end(), [](const std::string& n) {
        return n == "vertex_indices" || n == "vertex_index";
      }))
    return "its face element lists '" + face_lists.front() +
           "', which the reader does not take for a face's vertices: name the list "
           "vertex_indices";
  const bool ascii = format == "ascii";
  const bool little = format == "binary_little_endian";
  if (!ascii && !little && format != "binary_big_endian")
    return "its header's format '" + format +
           "' is none of PLY's (ascii, binary_little_endian, binary_big_endian)";

  const char* p = text.data() + data;
  const char* const end = text.data() + text.size();
  const auto space = [](char c) { return c == ' ' || c == '\t' || c == '\r'; };
  // The next ASCII token of the line as a whole number (a list's count), or false at the line's
  // end: assimp reads an ASCII element from one line (its values on two lines are two elements).
  const auto token = [&](unsigned long long* value) {
    while (p < end && space(*p)) ++p;
    if (p == end || *p == '\n') return false;
    const char* start = p;
    while (p < end && !space(*p) && *p != '\n') ++p;
    if (value) {
      *value = 0;
      for (const char* c = start; c < p && *c >= '0' && *c <= '9'; ++c)
        *value = std::min(*value * 10 + unsigned(*c - '0'), 1ull << 40);
    }
    return true;
  };
  // A binary list's count, in the file's byte order.
  const auto count = [&](int size) {
    unsigned long long v = 0;
    for (int b = 0; b < size; ++b) {
      const unsigned long long byte = static_cast<unsigned char>(p[little ? b : size - 1 - b]);
      v |= byte << (8 * b);
    }
    p += size;
    return v;
  };
  const auto declared = [&elements] {
    std::string list;
    for (const Element& d : elements)
      list += (list.empty() ? "" : ", ") + std::to_string(d.count) + " " + d.name;
    return list;
  };
  const auto ends = [&](const Element& e, unsigned long long i) {
    return "the file ends at " + e.name + " " + std::to_string(i) + " of the " +
           std::to_string(e.count) + " its header declares (" + declared() +
           "): truncated or corrupt";
  };
  for (const Element& e : elements) {
    // An element without properties takes no data; one with some takes a byte (binary) or two
    // (ASCII: a digit and a space) at least, so a count beyond that ends here without a walk.
    if (e.properties.empty()) continue;
    if (e.count > static_cast<unsigned long long>(end - p))
      return "the file has room for at most " +
             std::to_string(static_cast<unsigned long long>(end - p) / (ascii ? 2 : 1)) +
             " of the " + std::to_string(e.count) + " " + e.name + " its header declares (" +
             declared() + "): truncated or corrupt";
    for (unsigned long long i = 0; i < e.count; ++i) {
      bool short_of_data = false;
      if (ascii) {  // the element's line: the next one that is not blank
        while (p < end && (space(*p) || *p == '\n')) ++p;
        if (p == end) return ends(e, i);
      }
      const char* const line = p;
      for (const Property& prop : e.properties) {
        if (ascii) {
          unsigned long long n = 1;
          if (!token(prop.count_size ? &n : nullptr)) {
            short_of_data = true;
            break;
          }
          for (unsigned long long k = 0; prop.count_size && k < n && !short_of_data; ++k)
            short_of_data = !token(nullptr);
        } else {
          const unsigned long long n = prop.count_size == 0        ? 1
                                       : end - p < prop.count_size ? (short_of_data = true, 0)
                                                                   : count(prop.count_size);
          short_of_data = short_of_data || static_cast<unsigned long long>(end - p) < n * prop.size;
          if (!short_of_data) p += n * prop.size;
        }
        if (short_of_data) break;
      }
      if (short_of_data && ascii)
        return e.name + " " + std::to_string(i) + " (line " +
               std::to_string(1 + std::count(text.c_str(), line, '\n')) +
               ") has fewer values than the header's properties: truncated or corrupt";
      if (short_of_data) return ends(e, i);
      if (ascii)
        while (p < end && *p++ != '\n') {
        }
    }
  }
  // Data past the last declared element: a count written too low, whose rest assimp drops without
  // a word (a cloud of 2000 points under "element vertex 1000" scored as 1000). As text, any row
  // that is not blank; binary, at least one more item of the first element.
  if (ascii) {
    long rows = 0;
    for (bool blank = true; p < end; ++p) {
      if (*p == '\n') {
        blank = true;
      } else if (blank && !space(*p)) {
        blank = false;
        ++rows;
      }
    }
    if (rows > 0)
      return std::to_string(rows) + (rows == 1 ? " row follows" : " rows follow") + " the " +
             declared() +
             " its header declares: its counts are too low, and the rest would be dropped";
  } else if (!elements.empty() && elements.front().count > 0) {
    std::size_t item = 0;
    for (const Property& prop : elements.front().properties)
      item += prop.count_size ? prop.count_size : prop.size;
    if (item > 0 && static_cast<std::size_t>(end - p) >= item)
      return std::to_string(end - p) + " bytes follow the " + declared() +
             " its header declares: its counts are too low, and the rest would be dropped";
  }
  return "";
}

std::string contentHint(const std::string& path);

// A binary STL (a .stl not starting "solid", nor another format's content) holds 84 bytes and 50
// a triangle; one cut short got assimp's "Failed to determine STL storage representation".
// Returns where it ends, or "".
// What a .stl's first bytes say (nothing for another extension, another format's content, or a
// file shorter than a binary header).
struct StlHead {
  bool ascii_start = false;     // "solid" in lower case after spaces: what assimp reads as ASCII
  bool solid = false;           // "solid" in any case after a byte order mark and any white space
  bool binary_bytes = false;    // control bytes after the header: a binary STL's floats
  std::uint32_t triangles = 0;  // the binary header's count
  std::uintmax_t size = 0;
  // Text: an ASCII STL whatever its case and start. A size that fits its count is a binary STL
  // to the reader, whatever its header says.
  bool text() const { return solid && !binary_bytes && size != 84 + 50ull * triangles; }
};

std::optional<StlHead> stlHead(const std::string& path) {
  if (extensionOf(path) != ".stl") return std::nullopt;
  std::ifstream in(path, std::ios::binary);
  char head[500] = {};
  in.read(head, sizeof head);
  const auto n = static_cast<std::size_t>(in.gcount());
  std::error_code ec;
  StlHead h;
  h.size = fs::file_size(path, ec);
  if (n < 84 || ec || !contentHint(path).empty()) return std::nullopt;
  // An ASCII STL starts "solid", after a byte order mark or spaces as assimp allows. Many binary
  // STLs start their 80-byte header with "solid" too: their first 500 bytes hold bytes no text
  // holds (NUL, other control bytes, or above 127 in the floats), where an ASCII STL's do not.
  std::string_view start(head, 84);
  if (start.substr(0, 3) == "\xEF\xBB\xBF") start.remove_prefix(3);
  // assimp takes spaces before "solid", not line breaks, and "solid" in lower case only.
  std::string_view word = start;
  while (!word.empty() && (word.front() == ' ' || word.front() == '\t')) word.remove_prefix(1);
  h.ascii_start = word.substr(0, 5) == "solid";
  while (!word.empty() && std::isspace(static_cast<unsigned char>(word.front())))
    word.remove_prefix(1);
  std::string first(word.substr(0, 5));
  std::transform(first.begin(), first.end(), first.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  h.solid = first == "solid";
  // Control bytes (a float's zero bytes) mark binary data; bytes above 127 do not, as an ASCII
  // STL may name its solid in UTF-8 ("solid Würfel").
  h.binary_bytes = std::any_of(head + 84, head + n, [](char c) {
    const auto u = static_cast<unsigned char>(c);
    return u < 32 && u != '\t' && u != '\n' && u != '\r' && u != '\f';
  });
  std::memcpy(&h.triangles, head + 80, 4);  // little-endian, as the format and assimp read it
  return h;
}

std::string stlTruncation(const std::string& path) {
  const std::optional<StlHead> h = stlHead(path);
  if (!h) return "";
  const std::uintmax_t size = h->size;
  const std::uint32_t triangles = h->triangles;
  const bool ascii_start = h->ascii_start;
  // Text the reader would take for binary ("the file ends at triangle 5 of the 1886351212"):
  // readScene() hands it over as lowerCaseStl() writes it.
  if (h->text()) return "";
  if (size < 84 + 50ull * triangles)
    return "the file ends at triangle " + std::to_string((size - 84) / 50) + " of the " +
           std::to_string(triangles) + " its header declares: truncated or corrupt";
  // More data than counted, in a binary STL whose header starts "solid": the reader then takes
  // it for ASCII, and says it "contains no vertices".
  if (ascii_start && size > 84 + 50ull * triangles)
    return "a binary STL (its header starts with 'solid') holding " +
           std::to_string(size - 84 - 50ull * triangles) + " bytes after the " +
           std::to_string(triangles) +
           " triangles its header declares: the count is wrong, or data follow the triangles";
  return "";
}

// assimp picks its reader by the file's extension, so a file named for another format fails with
// that reader's complaint ("Failed to determine STL storage representation" for a PLY named .stl).
// What the first bytes say the file is, when that is not what its extension says: " (its content
// looks like PLY, not .stl: rename it)", else "".
std::string contentHint(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char head[84] = {};
  in.read(head, sizeof head);
  const std::streamsize n = in.gcount();
  const std::string start(head, static_cast<std::size_t>(std::max<std::streamsize>(n, 0)));
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  std::uint32_t triangles = 0;
  if (n >= 84) std::memcpy(&triangles, head + 80, 4);
  std::string looks, ext_of_content;
  // The first line that is not a comment, and its first word (OFF's magic, an OBJ's keyword).
  std::string first_word;
  {
    std::istringstream lines(start);
    for (std::string line; std::getline(lines, line);) {
      std::istringstream words(line);
      if (words >> first_word && first_word[0] != '#') break;
      first_word.clear();
    }
  }
  const auto offMagic = [](std::string w) {
    if (w.rfind("ST", 0) == 0) w.erase(0, 2);
    for (const char prefix : {'C', 'N', '4', 'n'})
      if (!w.empty() && w[0] == prefix) w.erase(0, 1);
    return w == "OFF";
  };
  std::string magic = start.substr(0, 3);
  std::transform(magic.begin(), magic.end(), magic.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (magic == "ply") {
    looks = "PLY";
    ext_of_content = ".ply";
  } else if (start.rfind("glTF", 0) == 0) {
    looks = "binary glTF";
    ext_of_content = ".glb";
  } else if (offMagic(first_word)) {
    looks = "OFF";
    ext_of_content = ".off";
  } else if (start.rfind("solid", 0) == 0 ||
             (!ec && n >= 84 && size == 84 + 50ull * triangles && triangles > 0)) {
    looks = "STL";
    ext_of_content = ".stl";
  } else if (start.find("\"asset\"") != std::string::npos ||
             (start.find_first_not_of(" \t\r\n") < start.size() &&
              start[start.find_first_not_of(" \t\r\n")] == '{')) {
    looks = "glTF";
    ext_of_content = ".gltf";
  } else if (first_word == "v" || first_word == "o" || first_word == "g" ||
             first_word == "mtllib" || start.find("\nv ") != std::string::npos) {
    looks = "OBJ";
    ext_of_content = ".obj";
  }
  const std::string ext = extensionOf(path);
  // assimp tries its other readers on a glTF it cannot read and answers with theirs ("OBJ:
  // Invalid face index." for a garbage .glb): say what a glTF starts with instead.
  if (looks.empty() && ext == ".glb")
    return " (a .glb starts with the bytes 'glTF' and this one does not: corrupt, or not a glTF)";
  if (looks.empty() && ext == ".gltf")
    return " (a .gltf is JSON text, starting with '{', and this one is not: corrupt, or not a "
           "glTF)";
  if (looks.empty() || ext == ext_of_content || (ext_of_content == ".gltf" && ext == ".glb"))
    return "";
  return " (its content looks like " + looks + ", not " + (ext.empty() ? "no extension" : ext) +
         ": rename it " + fs::path(path).stem().string() + ext_of_content + ")";
}

// What to add to assimp's error: the content's format where the name says another, else, for a
// scene assimp read but its validation refused (a face of the wrong kind, an index out of range,
// typically where a file was cut short), that the file may be truncated.
std::string errorHint(const std::string& path, const std::string& assimp_error) {
  const std::string hint = contentHint(path);
  if (!hint.empty()) return hint;
  // A file of another kind altogether (a scenario's .yaml named by mistake): assimp's guess at
  // its format ("Invalid .ply file: Incorrect magic number", for a YAML naming a .ply) misleads,
  // and so would "truncated or corrupt?".
  const std::string ext = extensionOf(path);
  static const char* const kMeshes[] = {".obj", ".stl", ".ply", ".off", ".gltf", ".glb"};
  if (std::none_of(std::begin(kMeshes), std::end(kMeshes), [&](const char* e) { return ext == e; }))
    return " (" +
           (ext.empty() ? std::string("a file without an extension") : "a " + ext + " file") +
           ": surfmap reads meshes and clouds as OBJ, STL, PLY, OFF or glTF/GLB)";
  // Vertices alone (a cloud exported as OBJ) are no mesh: not a corrupt file.
  if (assimp_error.find("contains no faces") != std::string::npos)
    return " (it holds vertices but no faces: a mesh is needed here)";
  if (assimp_error.rfind("Validation failed", 0) == 0) return " (truncated or corrupt?)";
  // A glTF assimp cannot parse at all (its JSON broken, a byte order mark before it, a text glTF
  // named .glb) is answered by whichever reader tried last.
  if (isGltf(path) && assimp_error.find("No suitable reader found") != std::string::npos)
    return std::string(" (read as glTF 2.0: is its JSON valid, without a byte order mark") +
           (ext == ".glb" ? ", and the file binary glTF? A text glTF is named .gltf)" : "?)");
  // assimp's STL messages say what its reader found, not what is wrong with the file.
  if (assimp_error.find("Failed to determine STL storage representation") != std::string::npos)
    return " (a binary STL whose size is not the 84 + 50 bytes a triangle its header counts: cut "
           "short, or bytes after its data)";
  if (assimp_error.find("Normal buffer size does not match position buffer size") !=
      std::string::npos)
    return " (an ASCII STL that ends inside a facet: truncated?)";
  if (assimp_error.find("STL: Invalid number of vertices") != std::string::npos)
    return " (an ASCII STL facet of other than 3 vertices, or one cut short)";
  return "";
}

// A NaN or infinite coordinate, as read (before JoinIdenticalVertices, which merges a NaN vertex
// into another and leaves a degenerate face): "" or its description. assimp's numbering of the
// vertices is not the file's (an OBJ's are per face corner), so the point is named by its value.
std::string nonFiniteVertex(const aiScene* scene) {
  for (unsigned int i = 0; i < scene->mNumMeshes; ++i) {
    const aiMesh* m = scene->mMeshes[i];
    for (unsigned int v = 0; m->mVertices && v < m->mNumVertices; ++v) {
      const aiVector3D& q = m->mVertices[v];
      if (!std::isfinite(q.x) || !std::isfinite(q.y) || !std::isfinite(q.z))
        return (std::ostringstream() << "a vertex at (" << q.x << ", " << q.y << ", " << q.z
                                     << ") is not a finite point")
            .str();
    }
  }
  return "";
}

// assimp 5.2 (Debian 12's) takes a binary PLY's first data byte for the header's line end when
// it is a line feed, skips it and reads everything after it one byte off (assimp issue #5341): a
// mesh then fails validation or aborts the process in assimp's triangulation, and a cloud loads
// silently as other points. That byte is the low byte of the first vertex's x, so about one binary
// PLY in 256 starts so, surfmap's own exports included (a 1 cm box's -0.005 m). Such a file is
// read with CGAL's PLY reader instead; a header ending in CR LF is read right by assimp.
bool assimpMisreadsPly(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string head(1 << 16, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(in.gcount()));
  if (head.size() < 3 || std::tolower(head[0]) != 'p' || std::tolower(head[1]) != 'l' ||
      std::tolower(head[2]) != 'y')
    return false;
  bool binary = false;
  for (std::size_t line = 0; line < head.size();) {
    const std::size_t next = head.find('\n', line);
    if (next == std::string::npos) return false;
    const std::string_view words(head.data() + line, next - line);
    binary = binary || words.rfind("format binary", 0) == 0;
    // "end_header" and a bare "\n": a header ending in "\r\n" is not misread.
    if (words == "end_header") return binary && next + 1 < head.size() && head[next + 1] == '\n';
    line = next + 1;
  }
  return false;
}

// assimp's glTF reader reports some faults of a file only to its logger and loads the rest: a
// face with an index past the last vertex is dropped ("Some faces had out-of-range indices"), and
// so are the vertices of an index count that is not a multiple of three. While one of these lives,
// the warnings of the import are collected (assimp's logger is the process's one; surfmap reads
// one mesh at a time).
class AssimpWarnings {
 public:
  AssimpWarnings() {
    Assimp::DefaultLogger::create("", Assimp::Logger::NORMAL, 0);
    Assimp::DefaultLogger::get()->attachStream(new Collect(&messages_), Assimp::Logger::Warn);
  }
  ~AssimpWarnings() { Assimp::DefaultLogger::kill(); }
  AssimpWarnings(const AssimpWarnings&) = delete;
  AssimpWarnings& operator=(const AssimpWarnings&) = delete;
  // The first warning that says triangles were dropped; "" when none did. (A LINES primitive's
  // odd vertex is dropped with a warning too, but lines are no surface.)
  std::string dropped() const {
    for (const std::string& m : messages_)
      if (m.find("out-of-range indices") != std::string::npos ||
          m.find("compatible with the TRIANGLES mode") != std::string::npos)
        return m;
    return "";
  }

 private:
  struct Collect : Assimp::LogStream {
    explicit Collect(std::vector<std::string>* out) : out(out) {}
    void write(const char* message) override {
      // "Warn,  T0: <message>\n": the message alone.
      std::string m(message);
      if (const std::size_t colon = m.find(": "); colon != std::string::npos) m.erase(0, colon + 2);
      while (!m.empty() && (m.back() == '\n' || m.back() == '\r')) m.pop_back();
      out->push_back(m);
    }
    std::vector<std::string>* out;
  };
  std::vector<std::string> messages_;
};

// A mesh to follow and score against needs a triangle with an area: one of only degenerate faces
// (three vertices on a line) has no surface to hit or sample.
void requireTriangles(const TriangleMesh& mesh, const std::string& path) {
  if (mesh.faces.empty()) throw std::runtime_error("mesh " + quoted(path) + " has no triangles");
  for (const Eigen::Vector3i& f : mesh.faces) {
    const Eigen::Vector3d& a = mesh.vertices[static_cast<std::size_t>(f[0])];
    if ((mesh.vertices[static_cast<std::size_t>(f[1])] - a)
            .cross(mesh.vertices[static_cast<std::size_t>(f[2])] - a)
            .norm() > 0.0)
      return;
  }
  throw std::runtime_error("mesh " + quoted(path) +
                           " has no triangle of non-zero area (every face is degenerate)");
}

// Appends a polygon's triangles to `mesh` (corners: its outline's positions, ids: their vertex
// numbers in `mesh`); fewer than 3 corners give none. A convex outline (every corner turning with
// the Newell normal), as most are, is a fan; CGAL triangulates the rest, since a fan folds a
// concave one over itself (an L-shaped hexagon: 4 m^2 instead of 3), and so did assimp's own
// triangulation for some (the same L listed from another corner: 0.16 m^2 instead of 0.12). The
// triangles are turned to face as the outline does.
void appendPolygon(TriangleMesh& mesh, const std::vector<Eigen::Vector3d>& corners,
                   const std::vector<int>& ids) {
  using Point = CGAL::Simple_cartesian<double>::Point_3;
  const std::size_t n = corners.size();
  if (n < 3) return;
  if (n == 3) {
    mesh.faces.emplace_back(ids[0], ids[1], ids[2]);
    return;
  }
  Eigen::Vector3d newell = Eigen::Vector3d::Zero();
  for (std::size_t k = 0; k < n; ++k) newell += corners[k].cross(corners[(k + 1) % n]);
  bool convex = true;
  for (std::size_t k = 0; k < n && convex; ++k) {
    const Eigen::Vector3d& b = corners[(k + 1) % n];
    convex = (b - corners[k]).cross(corners[(k + 2) % n] - b).dot(newell) >= 0.0;
  }
  std::vector<CGAL::Triple<int, int, int>> triangles;
  if (!convex) {
    std::vector<Point> outline;
    for (const Eigen::Vector3d& c : corners) outline.emplace_back(c.x(), c.y(), c.z());
    CGAL::Polygon_mesh_processing::triangulate_hole_polyline(outline,
                                                             std::back_inserter(triangles));
  }
  if (triangles.empty()) {  // convex, or an outline CGAL cannot triangulate: the fan
    for (std::size_t k = 2; k < n; ++k) mesh.faces.emplace_back(ids[0], ids[k - 1], ids[k]);
    return;
  }
  for (const auto& t : triangles) {
    int i = t.first, j = t.second, k = t.third;
    if ((corners[j] - corners[i]).cross(corners[k] - corners[i]).dot(newell) < 0.0) std::swap(j, k);
    mesh.faces.emplace_back(ids[i], ids[j], ids[k]);
  }
}

// glTF's KHR_mesh_quantization (integer positions with a node scale, as gltfpack writes by
// default): assimp 5.2 reads integer positions as floats, and the mesh becomes a point 1e-33 mm
// across or degenerate faces. Refused where a primitive's POSITION accessor is not FLOAT (5126);
// the extension named with float positions (quantized normals only) reads right. The JSON is
// the .gltf itself, or a .glb's first chunk; one that does not parse is left to assimp.
std::string unsupportedGltf(const std::string& path) {
  if (!isGltf(path)) return "";
  std::ifstream in(path, std::ios::binary);
  std::string text((std::istreambuf_iterator<char>(in)), {});
  if (text.find("KHR_mesh_quantization") == std::string::npos) return "";
  if (text.rfind("glTF", 0) == 0) {  // binary: a 12-byte header, then the JSON chunk
    std::uint32_t length = 0;
    if (text.size() < 20) return "";
    std::memcpy(&length, text.data() + 12, 4);
    if (text.size() < 20ull + length) return "";
    text = text.substr(20, length);
  }
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.contains("meshes") || !j.contains("accessors")) return "";
  const nlohmann::json& accessors = j["accessors"];
  for (const nlohmann::json& mesh : j["meshes"]) {
    if (!mesh.contains("primitives")) continue;
    for (const nlohmann::json& primitive : mesh["primitives"]) {
      const auto attributes = primitive.find("attributes");
      if (attributes == primitive.end() || !attributes->contains("POSITION")) continue;
      const nlohmann::json& index = (*attributes)["POSITION"];
      if (!index.is_number_unsigned() || index.get<std::size_t>() >= accessors.size()) continue;
      const nlohmann::json& accessor = accessors[index.get<std::size_t>()];
      if (accessor.value("componentType", 5126) != 5126)
        return "its positions are quantized (KHR_mesh_quantization: integer positions), which "
               "the reader misreads: export it without quantization (gltfpack -noq), or as PLY "
               "or OBJ";
    }
  }
  return "";
}

// What assimp's OBJ reader would take wrong in an .obj, said with its line; "" when nothing is:
// - a UTF-8 byte order mark, which it reads into the first line (its vertex is lost, and a face
//   then indexes a vertex "out of range");
// - a vertex with fewer than 3 numbers, or a word where one goes (v 0.2 0.2 O.6), which it reads
//   as 0 or drops, with the same "out of range" later;
// - a vertex weight w other than 1 (v x y z w), by which it divides the position: OBJ's weights
//   are for rational curves and surfaces, and a polygon mesh takes none (6 or 7 numbers are a
//   vertex colour, which is fine);
// - a comment after a face's indices, which it takes for an index ("Invalid face index").
std::string objProblem(const std::string& path) {
  if (extensionOf(path) != ".obj") return "";
  std::ifstream in(path, std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  const bool bom = text.rfind("\xEF\xBB\xBF", 0) == 0;
  // Lines end at \n, \r or \f, as assimp's reader splits them (a file of \r alone, from an old
  // Mac, is lines too); an empty piece between \r and \n is no line.
  std::size_t at_line = bom ? 3 : 0;
  long number = 0;
  bool continued = false;
  while (at_line < text.size()) {
    const std::size_t stop = text.find_first_of("\n\r\f", at_line);
    std::string line =
        text.substr(at_line, stop == std::string::npos ? std::string::npos : stop - at_line);
    at_line = stop == std::string::npos ? text.size() : stop + 1;
    if (line.empty() && stop != std::string::npos && stop > 0 && text[stop - 1] == '\r' &&
        text[stop] == '\n')
      continue;  // the \n of a \r\n
    ++number;
    const auto where = [&number] { return "OBJ: line " + std::to_string(number) + ": "; };
    // A continued line (ending in \) is judged by assimp, with the lines it continues into.
    const bool continues = !line.empty() && line.back() == '\\';
    if (continued || continues) {
      continued = continues;
      continue;
    }
    const std::size_t at = line.find_first_not_of(" \t");
    const bool data = at != std::string::npos && line.size() >= at + 2 &&
                      (line[at + 1] == ' ' || line[at + 1] == '\t') &&
                      (line[at] == 'v' || line[at] == 'f');
    // The mark spoils the first line only: a comment or a material there loses nothing.
    if (number == 1 && bom && data)
      return where() + "the file starts with a UTF-8 byte order mark, which the reader takes " +
             "for part of this line (and so loses it): save the file without one";
    if (!data) continue;
    if (line[at] == 'f') {
      if (line.find('#', at) != std::string::npos)
        return where() + "a comment after a face's indices, which the reader takes for an " +
               "index: put it on a line of its own";
      continue;
    }
    std::vector<double> values;
    const char* c = line.c_str() + at + 1;
    while (true) {
      while (*c == ' ' || *c == '\t') ++c;
      if (*c == '\0' || *c == '#') break;
      char* end = nullptr;
      const double v = std::strtod(c, &end);
      if (end == c || !(*end == '\0' || *end == ' ' || *end == '\t' || *end == '#')) {
        const char* word_end = c;
        while (*word_end != '\0' && *word_end != ' ' && *word_end != '\t') ++word_end;
        return where() + "'" + std::string(c, word_end) + "' where a vertex's number goes";
      }
      values.push_back(v);
      c = end;
    }
    if (values.size() < 3)
      return where() + "a vertex with " + std::to_string(values.size()) +
             (values.size() == 1 ? " number" : " numbers") + " (x y z are needed)";
    if (values.size() == 4 && values[3] != 1.0)
      return where() + "a vertex weight w = " + (std::ostringstream() << values[3]).str() +
             ", by which the reader would divide the position (a polygon mesh takes none): " +
             "remove it";
  }
  return "";
}

// A PLY that assimp misreads (see assimpMisreadsPly) through CGAL. As assimp gives it: with faces,
// the vertices the faces use (a vertex no face names would move the mesh's bounds, and so the
// plan), each polygon triangulated by appendPolygon; without faces, every vertex, as a cloud.
TriangleMesh readWithCgal(const std::string& path) {
  using Point = CGAL::Simple_cartesian<double>::Point_3;
  std::vector<Point> points;
  std::vector<std::vector<std::size_t>> polygons;
  if (!CGAL::IO::read_PLY(path, points, polygons, CGAL::parameters::verbose(false)))
    throw std::runtime_error("cannot read " + quoted(path) + ": not a PLY file CGAL can read");
  for (const Point& q : points)
    if (!std::isfinite(q.x()) || !std::isfinite(q.y()) || !std::isfinite(q.z()))
      throw std::runtime_error((std::ostringstream()
                                << "cannot read " << quoted(path) << ": a vertex at (" << q.x()
                                << ", " << q.y() << ", " << q.z() << ") is not a finite point")
                                   .str());
  // Each used vertex's new number (-1: unused); every vertex is used by a cloud.
  std::vector<int> number(points.size(), polygons.empty() ? 0 : -1);
  for (const std::vector<std::size_t>& poly : polygons)
    for (const std::size_t i : poly) {
      if (i >= points.size())
        throw std::runtime_error(
            "cannot read " + quoted(path) + ": a face names vertex " +
            // A negative index in the file, read into an unsigned one.
            (i > static_cast<std::size_t>(std::numeric_limits<long long>::max())
                 ? std::to_string(static_cast<long long>(i))
                 : std::to_string(i)) +
            (points.empty() ? std::string(", and the file has none")
                            : " of " + std::to_string(points.size()) + " (0 to " +
                                  std::to_string(points.size() - 1) + ")"));
      if (poly.size() >= 3) number[i] = 0;
    }
  TriangleMesh mesh;
  for (std::size_t i = 0; i < points.size(); ++i)
    if (number[i] == 0) {
      number[i] = static_cast<int>(mesh.vertices.size());
      mesh.vertices.emplace_back(points[i].x(), points[i].y(), points[i].z());
    }
  const auto at = [&](std::size_t i) {
    return Eigen::Vector3d(points[i].x(), points[i].y(), points[i].z());
  };
  for (const std::vector<std::size_t>& poly : polygons) {
    std::vector<Eigen::Vector3d> corners;
    std::vector<int> ids;
    for (const std::size_t k : poly) {
      corners.push_back(at(k));
      ids.push_back(number[k]);
    }
    appendPolygon(mesh, corners, ids);
  }
  return mesh;
}

// Every mesh of the scene in one TriangleMesh, a glTF's turned to +z up (isGltf), its polygons
// triangulated here (appendPolygon), not by assimp; points and lines keep their vertices but give
// no faces.
TriangleMesh merged(const aiScene* scene, const std::string& path) {
  TriangleMesh mesh;
  for (unsigned int i = 0; i < scene->mNumMeshes; ++i) {
    const aiMesh* m = scene->mMeshes[i];
    if (m->mNumVertices > 0 && !m->mVertices)
      throw std::runtime_error("cannot read " + quoted(path) + ": vertices without positions");
    const int offset = static_cast<int>(mesh.vertices.size());
    for (unsigned int v = 0; v < m->mNumVertices; ++v)
      mesh.vertices.emplace_back(m->mVertices[v].x, m->mVertices[v].y, m->mVertices[v].z);
    std::vector<Eigen::Vector3d> corners;
    std::vector<int> ids;
    for (unsigned int f = 0; f < m->mNumFaces; ++f) {
      const aiFace& face = m->mFaces[f];
      corners.clear();
      ids.clear();
      for (unsigned int k = 0; k < face.mNumIndices; ++k) {
        const aiVector3D& v = m->mVertices[face.mIndices[k]];
        corners.emplace_back(v.x, v.y, v.z);
        ids.push_back(offset + static_cast<int>(face.mIndices[k]));
      }
      appendPolygon(mesh, corners, ids);  // points and lines give no faces
    }
  }
  if (isGltf(path))
    for (Eigen::Vector3d& v : mesh.vertices) v = Eigen::Vector3d(v.x(), -v.z(), v.y());
  return mesh;
}

}  // namespace

namespace {

// An ASCII STL whose keywords are not all in lower case ("SOLID", "FACET NORMAL", "Vertex": some
// CAD exporters write them so, and readers commonly take them), or which has line breaks before
// "solid": assimp's reader takes the first for binary and finds no facets in the second. Returns
// the text with its start trimmed to "solid" and every keyword in lower case, or nothing where the
// file is read as it is (binary, another format, or keywords already in lower case). Written here
// because assimp has no option for it; the keywords are the format's nine.
std::optional<std::string> lowerCaseStl(const std::string& path) {
  // Judged by its first bytes, so that a binary STL is not read whole here before assimp reads it.
  if (const std::optional<StlHead> h = stlHead(path); !h || !h->text()) return std::nullopt;
  std::ifstream in(path, std::ios::binary);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::size_t start = text.compare(0, 3, "\xEF\xBB\xBF") == 0 ? 3 : 0;
  while (start < text.size() && std::isspace(static_cast<unsigned char>(text[start]))) ++start;
  const auto lower = [](std::string w) {
    std::transform(w.begin(), w.end(), w.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return w;
  };
  static const std::string kKeywords[] = {"solid",  "facet",   "normal",   "outer",   "loop",
                                          "vertex", "endloop", "endfacet", "endsolid"};
  bool changed = start > 0;
  std::string out = text.substr(start);
  for (std::size_t i = 0; i < out.size();) {
    if (std::isspace(static_cast<unsigned char>(out[i]))) {
      ++i;
      continue;
    }
    std::size_t j = i;
    while (j < out.size() && !std::isspace(static_cast<unsigned char>(out[j]))) ++j;
    const std::string word = out.substr(i, j - i);
    const std::string low = lower(word);
    if (low != word &&
        std::find(std::begin(kKeywords), std::end(kKeywords), low) != std::end(kKeywords)) {
      out.replace(i, j - i, low);
      changed = true;
    }
    i = j;
  }
  if (!changed) return std::nullopt;
  return out;
}

// An OBJ whose `mtllib` names a folder (`mtllib .`, as some exporters write with no materials):
// assimp fails to read the folder as a file ("File read error") and gives up on the mesh, while a
// missing material file it only warns about. Returns the text with such lines left out (surfmap
// reads positions only), or nothing where the file is read as it is.
std::optional<std::string> objWithoutFolderMaterials(const std::string& path) {
  if (extensionOf(path) != ".obj") return std::nullopt;
  // Whether the line names a folder as its material library.
  const auto folderLibrary = [&](const std::string& line) {
    const std::size_t at = line.find_first_not_of(" \t");
    if (at == std::string::npos || line.compare(at, 6, "mtllib") != 0) return false;
    const std::size_t from = line.find_first_not_of(" \t", at + 6);
    const std::size_t to = line.find_last_not_of(" \t\r");
    if (from == std::string::npos || from == at + 6) return false;
    std::error_code ec;
    return fs::is_directory(fs::path(path).parent_path() / line.substr(from, to + 1 - from), ec);
  };
  std::string line;
  bool found = false;
  for (std::ifstream in(path, std::ios::binary); !found && std::getline(in, line);)
    found = folderLibrary(line);
  if (!found) return std::nullopt;
  std::string out;
  for (std::ifstream in(path, std::ios::binary); std::getline(in, line);)
    out += folderLibrary(line) ? "\n" : line + "\n";  // blank: assimp's line numbers kept
  return out;
}

// importer.ReadFile, or ReadFileFromMemory for an STL that lowerCaseStl() rewrites or an OBJ that
// objWithoutFolderMaterials() does.
const aiScene* readScene(Assimp::Importer& importer, const std::string& path, unsigned flags,
                         std::string& buffer) {
  if (std::optional<std::string> text = lowerCaseStl(path)) {
    buffer = std::move(*text);
    return importer.ReadFileFromMemory(buffer.data(), buffer.size(), flags, "stl");
  }
  if (std::optional<std::string> text = objWithoutFolderMaterials(path)) {
    buffer = std::move(*text);
    return importer.ReadFileFromMemory(buffer.data(), buffer.size(), flags, "obj");
  }
  return importer.ReadFile(path, flags);
}

}  // namespace

TriangleMesh loadMesh(const std::string& path) {
  std::error_code ec;
  if (!fs::exists(path, ec))
    throw std::runtime_error("mesh file " + quoted(path) + " does not exist");
  if (fs::is_regular_file(path, ec) && fs::file_size(path, ec) == 0)
    throw std::runtime_error("mesh file " + quoted(path) + " is empty");
  if (fs::is_directory(path, ec))
    throw std::runtime_error("mesh file " + quoted(path) + " is a folder; give a mesh file");
  if (const std::string cut = plyTruncation(path) + stlTruncation(path) +
                              offIndexError(path, true) + unsupportedGltf(path) + objProblem(path);
      !cut.empty())
    throw std::runtime_error("cannot read mesh " + quoted(path) + ": " + cut);
  if (assimpMisreadsPly(path)) {
    TriangleMesh mesh = readWithCgal(path);
    requireTriangles(mesh, path);
    return mesh;
  }

  Assimp::Importer importer;
  // Validation runs first and turns a misparsed file into an error rather than a crash in the
  // later steps. Only positions matter; dropping normals and texture coordinates lets
  // JoinIdenticalVertices weld the per-face vertices of STL and OBJ by position alone.
  importer.SetPropertyInteger(AI_CONFIG_PP_RVC_FLAGS,
                              aiComponent_NORMALS | aiComponent_TANGENTS_AND_BITANGENTS |
                                  aiComponent_COLORS | aiComponent_TEXCOORDS |
                                  aiComponent_BONEWEIGHTS);
  // The node transforms are applied between the steps assimp runs before PreTransformVertices
  // and those it runs after it, so the steps and their order are assimp's own.
  const auto fail = [&] {
    return std::runtime_error("cannot read mesh " + quoted(path) + ": " +
                              oneLine(importer.GetErrorString()) +
                              errorHint(path, importer.GetErrorString()));
  };
  const AssimpWarnings warnings;
  std::string buffer;
  const aiScene* scene = readScene(
      importer, path, aiProcess_ValidateDataStructure | aiProcess_RemoveComponent, buffer);
  if (!scene) throw fail();
  if (const std::string lost = isGltf(path) ? warnings.dropped() : ""; !lost.empty())
    throw std::runtime_error("cannot read mesh " + quoted(path) + ": " + lost +
                             " (the file is corrupt)");
  if (const std::string bad = readAsOff(scene) ? offIndexError(path) : ""; !bad.empty())
    throw std::runtime_error("cannot read mesh " + quoted(path) + ": " + bad);
  if (const std::string bad = nonFiniteVertex(scene); !bad.empty())
    throw std::runtime_error("cannot read mesh " + quoted(path) + ": " + bad);
  applyNodeTransforms(ownScene(importer));
  scene = importer.ApplyPostProcessing(aiProcess_PreTransformVertices |
                                       aiProcess_JoinIdenticalVertices);
  if (!scene) throw fail();

  TriangleMesh mesh = merged(scene, path);
  requireTriangles(mesh, path);
  return mesh;
}

TriangleMesh loadPointsOrMesh(const std::string& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw std::runtime_error("file " + quoted(path) + " does not exist");
  if (fs::is_regular_file(path, ec) && fs::file_size(path, ec) == 0)
    throw std::runtime_error("file " + quoted(path) + " is empty");
  if (fs::is_directory(path, ec))
    throw std::runtime_error("file " + quoted(path) + " is a folder; give a mesh or cloud file");
  if (const std::string cut = plyTruncation(path) + stlTruncation(path) +
                              offIndexError(path, true) + unsupportedGltf(path) + objProblem(path);
      !cut.empty())
    throw std::runtime_error("cannot read " + quoted(path) + ": " + cut);
  if (assimpMisreadsPly(path)) return readWithCgal(path);
  Assimp::Importer importer;
  // Validation rejects a mesh without faces, i.e. every point cloud, so it runs only where there
  // are faces. No JoinIdenticalVertices: in a cloud every point is a sample of its own.
  const AssimpWarnings warnings;
  std::string buffer;
  const aiScene* scene = readScene(importer, path, 0, buffer);
  const auto fail = [&] {
    return std::runtime_error("cannot read " + quoted(path) + ": " +
                              oneLine(importer.GetErrorString()) +
                              errorHint(path, importer.GetErrorString()));
  };
  if (!scene) throw fail();
  if (const std::string lost = isGltf(path) ? warnings.dropped() : ""; !lost.empty())
    throw std::runtime_error("cannot read " + quoted(path) + ": " + lost +
                             " (the file is corrupt)");
  if (const std::string bad = readAsOff(scene) ? offIndexError(path) : ""; !bad.empty())
    throw std::runtime_error("cannot read " + quoted(path) + ": " + bad);
  if (const std::string bad = nonFiniteVertex(scene); !bad.empty())
    throw std::runtime_error("cannot read " + quoted(path) + ": " + bad);
  bool has_faces = false;
  for (unsigned int i = 0; i < scene->mNumMeshes; ++i)
    has_faces |= scene->mMeshes[i]->mNumFaces > 0;
  if (has_faces) {
    scene = importer.ApplyPostProcessing(aiProcess_ValidateDataStructure);
    if (!scene) throw fail();
    applyNodeTransforms(ownScene(importer));  // see loadMesh
    scene = importer.ApplyPostProcessing(aiProcess_PreTransformVertices);
    if (!scene) throw fail();
  }
  return merged(scene, path);
}

void saveMesh(const TriangleMesh& mesh, const std::string& path) {
  const char* id = formatFor(path);
  const auto fail = [&](const std::string& why) {
    return std::runtime_error("cannot write mesh " + quoted(path) + ": " + why);
  };
  if (mesh.faces.empty()) throw fail("the mesh has no triangles");
  const int nv = static_cast<int>(mesh.vertices.size());
  for (const Eigen::Vector3i& f : mesh.faces)
    if (f.minCoeff() < 0 || f.maxCoeff() >= nv) throw fail("a face indexes a missing vertex");

  // OBJ and glTF also write side files (.mtl, .bin) named after the main file, so everything is
  // staged under its final name in a scratch folder beside the target and then moved out.
  const fs::path target(path);
  const fs::path parent = target.parent_path();
  const fs::path staging = tempBeside(path);
  std::error_code ec;
  fs::remove_all(staging, ec);
  if (!fs::create_directory(staging, ec)) throw fail(ec ? ec.message() : "cannot stage");
  try {
    const fs::path staged = staging / target.filename();
    try {
      if (isGltf(path)) {
        TriangleMesh y_up = mesh;
        for (Eigen::Vector3d& v : y_up.vertices) v = Eigen::Vector3d(v.x(), v.z(), -v.y());
        writeFile(y_up, id, staged);
      } else {
        writeFile(mesh, id, staged);
      }
    } catch (const std::exception& e) {
      throw fail(e.what());
    }
    // Side files first, so the main file never names one that is missing.
    for (const fs::directory_entry& entry : fs::directory_iterator(staging)) {
      if (entry.path() == staged) continue;
      fs::rename(entry.path(), parent / entry.path().filename(), ec);
      if (ec) throw fail(ec.message());
    }
    fs::rename(staged, target, ec);
    if (ec) throw fail(ec.message());
    fs::remove(staging, ec);
  } catch (...) {
    fs::remove_all(staging, ec);
    throw;
  }
}

Eigen::Vector3i errorColour(double value, double scale) {
  if (std::isnan(value)) return {128, 128, 128};
  // Four stops: blue (0, 0, 255), cyan-green (0, 255, 0) at 1/3, yellow at 2/3, red at 1.
  const double u = std::clamp(value / scale, 0.0, 1.0) * 3.0;
  const Eigen::Vector3d stops[4] = {{0, 0, 255}, {0, 255, 0}, {255, 255, 0}, {255, 0, 0}};
  const int i = std::min(2, static_cast<int>(u));
  const Eigen::Vector3d c = stops[i] + (u - i) * (stops[i + 1] - stops[i]);
  return c.array().round().cast<int>();
}

// Written here rather than through assimp: its PLY exporter writes colours but no custom vertex
// property, and the scalar is what CloudCompare and MeshLab colour, filter and histogram.
void saveMeshWithVertexValues(const TriangleMesh& mesh, const std::vector<double>& values,
                              double scale, const std::string& path) {
  const auto fail = [&](const std::string& why) {
    return std::runtime_error("cannot write mesh " + quoted(path) + ": " + why);
  };
  if (values.size() != mesh.vertices.size())
    throw fail("one value per vertex expected, got " + std::to_string(values.size()) + " for " +
               std::to_string(mesh.vertices.size()) + " vertices");
  if (!(scale > 0.0)) throw fail("the colour scale must be positive");
  const int nv = static_cast<int>(mesh.vertices.size());
  for (const Eigen::Vector3i& f : mesh.faces)
    if (f.minCoeff() < 0 || f.maxCoeff() >= nv) throw fail("a face indexes a missing vertex");

  std::string out =
      "ply\nformat binary_little_endian 1.0\ncomment surfmap: quality = distance to the ground "
      "truth (m); colour blue 0 to red " +
      std::to_string(scale) + " m\nelement vertex " + std::to_string(nv) +
      "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty "
      "uchar green\nproperty uchar blue\nproperty float quality\nelement face " +
      std::to_string(mesh.faces.size()) + "\nproperty list uchar int vertex_indices\nend_header\n";
  const auto put = [&out](const auto& v) {
    // PLY's binary_little_endian is the host order on every platform Debian builds this for.
    static_assert(sizeof(float) == 4 && sizeof(std::int32_t) == 4);
    out.append(reinterpret_cast<const char*>(&v), sizeof v);
  };
  for (int i = 0; i < nv; ++i) {
    const Eigen::Vector3d& p = mesh.vertices[static_cast<std::size_t>(i)];
    const double value = values[static_cast<std::size_t>(i)];
    put(static_cast<float>(p.x()));
    put(static_cast<float>(p.y()));
    put(static_cast<float>(p.z()));
    const Eigen::Vector3i c = errorColour(value, scale);
    for (int k = 0; k < 3; ++k) put(static_cast<std::uint8_t>(c[k]));
    put(static_cast<float>(value));
  }
  for (const Eigen::Vector3i& f : mesh.faces) {
    put(static_cast<std::uint8_t>(3));
    for (int k = 0; k < 3; ++k) put(static_cast<std::int32_t>(f[k]));
  }
  const std::string tmp = tempBeside(path);
  try {
    writeChecked(tmp, out.data(), out.size());
  } catch (const std::exception& e) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw fail(e.what());
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw fail(ec.message());
  }
}

TriangleMesh transformed(const TriangleMesh& mesh, double scale, const Eigen::Isometry3d& T) {
  TriangleMesh out = mesh;
  for (Eigen::Vector3d& v : out.vertices) v = T * (scale * v);
  return out;
}

Eigen::AlignedBox3d bounds(const TriangleMesh& mesh) {
  Eigen::AlignedBox3d box;
  for (const Eigen::Vector3d& v : mesh.vertices) box.extend(v);
  return box;
}

namespace {

// Each vertex named by its coordinates: the first index holding them (a soup's copies of one
// corner get one name).
std::vector<std::size_t> vertexNames(const TriangleMesh& mesh) {
  std::unordered_map<std::string, std::size_t> name;
  std::vector<std::size_t> id(mesh.vertices.size());
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Eigen::Vector3d& v = mesh.vertices[i];
    id[i] =
        name.emplace(std::string(reinterpret_cast<const char*>(v.data()), sizeof(double) * 3), i)
            .first->second;
  }
  return id;
}

}  // namespace

std::vector<MeshPart> meshParts(const TriangleMesh& mesh) {
  // Union-find over the vertex names; a few lines, where a CGAL connected-components call would
  // first need the soup turned into a valid polygon mesh (which a broken file may not be).
  const std::vector<std::size_t> id = vertexNames(mesh);
  std::vector<std::size_t> parent(mesh.vertices.size());
  for (std::size_t i = 0; i < parent.size(); ++i) parent[i] = i;
  const auto root = [&](std::size_t i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  for (const Eigen::Vector3i& f : mesh.faces)
    for (int k = 1; k < 3; ++k) {
      const std::size_t a = root(id[static_cast<std::size_t>(f[0])]);
      const std::size_t b = root(id[static_cast<std::size_t>(f[k])]);
      if (a != b) parent[std::max(a, b)] = std::min(a, b);
    }
  std::unordered_map<std::size_t, MeshPart> parts;
  for (const Eigen::Vector3i& f : mesh.faces) {
    MeshPart& part = parts[root(id[static_cast<std::size_t>(f[0])])];
    const Eigen::Vector3d& a = mesh.vertices[static_cast<std::size_t>(f[0])];
    const Eigen::Vector3d& b = mesh.vertices[static_cast<std::size_t>(f[1])];
    const Eigen::Vector3d& c = mesh.vertices[static_cast<std::size_t>(f[2])];
    part.area_m2 += 0.5 * (b - a).cross(c - a).norm();
    part.bounds.extend(a);
    part.bounds.extend(b);
    part.bounds.extend(c);
    ++part.faces;
  }
  std::vector<MeshPart> out;
  for (auto& entry : parts) out.push_back(entry.second);
  std::sort(out.begin(), out.end(), [](const MeshPart& x, const MeshPart& y) {
    return x.area_m2 != y.area_m2 ? x.area_m2 > y.area_m2 : x.faces > y.faces;
  });
  return out;
}

std::size_t edgesWoundAlike(const TriangleMesh& mesh) {
  // Counted here rather than by CGAL's orient_polygon_soup, which reorients a soup instead of
  // saying whether it needed to: each directed edge by its ends' names.
  const std::vector<std::size_t> id = vertexNames(mesh);
  std::unordered_map<std::uint64_t, int> directed;
  for (const Eigen::Vector3i& f : mesh.faces)
    for (int k = 0; k < 3; ++k) {
      const auto a = static_cast<std::uint64_t>(id[static_cast<std::size_t>(f[k])]);
      const auto b = static_cast<std::uint64_t>(id[static_cast<std::size_t>(f[(k + 1) % 3])]);
      if (a != b) ++directed[(a << 32) | b];
    }
  // Run twice one way and never the other: two faces wound alike. A face given twice (its edges
  // run twice each way) or three faces on one edge (a T, run both ways) are other faults.
  std::size_t alike = 0;
  for (const auto& [key, count] : directed)
    if (count >= 2 && directed.count((key << 32) | (key >> 32)) == 0) ++alike;
  return alike;
}

}  // namespace surfmap::scene
