#include "sim/stl_io.hpp"

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <map>
#include <system_error>
#include <vector>

#include "calib/input_error.hpp"

namespace lscan::sim {
namespace {

void putFloat(std::vector<char>& out, double v) {
  const float f = static_cast<float>(v);
  std::uint32_t bits;
  std::memcpy(&bits, &f, 4);
  for (int k = 0; k < 4; ++k) out.push_back(static_cast<char>((bits >> (8 * k)) & 0xFF));
}

std::uint32_t getU32(const unsigned char* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

float getFloat(const unsigned char* p) {
  const std::uint32_t bits = getU32(p);
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

}  // namespace

void writeBinaryStl(const std::filesystem::path& path, const Mesh& mesh) {
  std::vector<char> out(80, ' ');
  const char title[] = "lscan prism target (mm), lscan simulate model";
  std::memcpy(out.data(), title, sizeof(title) - 1);
  const auto n = static_cast<std::uint32_t>(mesh.faces.size());
  for (int k = 0; k < 4; ++k) out.push_back(static_cast<char>((n >> (8 * k)) & 0xFF));
  for (const auto& f : mesh.faces) {
    const Eigen::Vector3d& a = mesh.vertices_mm[f[0]];
    const Eigen::Vector3d& b = mesh.vertices_mm[f[1]];
    const Eigen::Vector3d& c = mesh.vertices_mm[f[2]];
    const Eigen::Vector3d normal = (b - a).cross(c - a).normalized();
    for (int k = 0; k < 3; ++k) putFloat(out, normal[k]);
    for (const Eigen::Vector3d* v : {&a, &b, &c}) {
      for (int k = 0; k < 3; ++k) putFloat(out, (*v)[k]);
    }
    out.push_back(0);
    out.push_back(0);
  }
  const std::filesystem::path tmp = path.string() + ".tmp";
  {
    std::ofstream file(tmp, std::ios::binary | std::ios::trunc);
    if (!file) throw InputError(path.string(), 0, "", "cannot write the STL file");
    file.write(out.data(), static_cast<std::streamsize>(out.size()));
    if (!file) throw InputError(path.string(), 0, "", "cannot write the STL file");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw InputError(path.string(), 0, "", "cannot rename the STL file: " + ec.message());
}

Mesh readBinaryStl(const std::filesystem::path& path) {
  std::ifstream file(path, std::ios::binary);
  if (!file) throw InputError(path.string(), 0, "", "cannot open the STL file");
  const std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(file)),
                                         std::istreambuf_iterator<char>());
  if (bytes.size() < 84) throw InputError(path.string(), 0, "", "too short for a binary STL");
  const std::uint32_t n = getU32(bytes.data() + 80);
  if (bytes.size() != 84 + 50ull * n) {
    throw InputError(path.string(), 0, "",
                     "size does not match the face count " + std::to_string(n));
  }
  Mesh mesh;
  std::map<std::array<float, 3>, int> index;
  for (std::uint32_t i = 0; i < n; ++i) {
    const unsigned char* p = bytes.data() + 84 + 50ull * i + 12;
    std::array<int, 3> face{};
    for (int k = 0; k < 3; ++k) {
      const std::array<float, 3> v{getFloat(p + 12 * k), getFloat(p + 12 * k + 4),
                                   getFloat(p + 12 * k + 8)};
      for (float x : v) {
        if (!std::isfinite(x)) throw InputError(path.string(), 0, "", "non-finite vertex");
      }
      auto [it, inserted] = index.emplace(v, static_cast<int>(mesh.vertices_mm.size()));
      if (inserted) mesh.vertices_mm.emplace_back(v[0], v[1], v[2]);
      face[k] = it->second;
    }
    mesh.faces.push_back(face);
    mesh.materials.push_back(SurfaceMaterial::kHousing);
  }
  return mesh;
}

}  // namespace lscan::sim
