#include "tests/test_support.h"

#include <array>
#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <sys/wait.h>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <utility>
#include <vector>

namespace blend::test {

std::optional<std::string> data_dir() {
  namespace fs = std::filesystem;
  if (const char* env = std::getenv("BLEND_DATA"); env && fs::is_directory(env)) {
    return std::string(env);
  }
  const fs::path p = fs::path(BLEND_SOURCE_DIR) / ".." / "shared" / "data";
  if (fs::is_directory(p)) return fs::canonical(p).string();
  return std::nullopt;
}

std::optional<std::string> data_file(const std::string& name) {
  auto dir = data_dir();
  if (!dir) return std::nullopt;
  const auto p = std::filesystem::path(*dir) / name;
  if (!std::filesystem::exists(p)) return std::nullopt;
  return p.string();
}

ProgramResult run_blend(const std::string& args) {
  return run_shell(std::string(BLEND_BINARY_DIR) + "/experiments/blend " + args);
}

ProgramResult run_shell(const std::string& command) {
  const std::string cmd = command + " 2>&1";
  ProgramResult r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.output.append(buf, n);
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

Mesh grid(int nx, int ny, double sx, double sy) {
  MatX3 V((nx + 1) * (ny + 1), 3);
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i)
      V.row(j * (nx + 1) + i) << sx * i / nx, sy * j / ny, 0.0;
  MatX3i F(2 * nx * ny, 3);
  int f = 0;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const int a = j * (nx + 1) + i, b = a + 1, c = a + nx + 1, d = c + 1;
      F.row(f++) << a, b, d;
      F.row(f++) << a, d, c;
    }
  return make_mesh(V, F);
}

Mesh triangle() {
  MatX3 V(3, 3);
  V << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  MatX3i F(1, 3);
  F << 0, 1, 2;
  return make_mesh(V, F);
}

Mesh tetrahedron() {
  MatX3 V(4, 3);
  V << 1, 1, 1, 1, -1, -1, -1, 1, -1, -1, -1, 1;
  MatX3i F(4, 3);
  F << 0, 1, 2, 0, 3, 1, 0, 2, 3, 1, 3, 2;
  return make_mesh(V, F);
}

Mesh icosphere(int subdivisions) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> V = {{-1, t, 0}, {1, t, 0},   {-1, -t, 0}, {1, -t, 0},
                                    {0, -1, t}, {0, 1, t},   {0, -1, -t}, {0, 1, -t},
                                    {t, 0, -1}, {t, 0, 1},   {-t, 0, -1}, {-t, 0, 1}};
  std::vector<std::array<int, 3>> F = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                       {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                       {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                       {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (auto& v : V) v.normalize();
  for (int s = 0; s < subdivisions; ++s) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      V.push_back((V[a] + V[b]).normalized());
      mid[key] = static_cast<int>(V.size()) - 1;
      return static_cast<int>(V.size()) - 1;
    };
    std::vector<std::array<int, 3>> G;
    for (auto [a, b, c] : F) {
      const int ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
      G.push_back({a, ab, ca});
      G.push_back({b, bc, ab});
      G.push_back({c, ca, bc});
      G.push_back({ab, bc, ca});
    }
    F.swap(G);
  }
  MatX3 VM(static_cast<Eigen::Index>(V.size()), 3);
  for (size_t i = 0; i < V.size(); ++i) VM.row(static_cast<Eigen::Index>(i)) = V[i].transpose();
  MatX3i FM(static_cast<Eigen::Index>(F.size()), 3);
  for (size_t i = 0; i < F.size(); ++i)
    FM.row(static_cast<Eigen::Index>(i)) << F[i][0], F[i][1], F[i][2];
  return make_mesh(VM, FM);
}

void place(Mesh& patch, const Eigen::Vector3d& at, const Eigen::Vector3d& n,
           const Eigen::Vector3d& tangent, double gap) {
  const Eigen::Vector3d eu = (tangent - tangent.dot(n) * n).normalized();
  Eigen::Matrix3d R;
  R.col(0) = eu;
  R.col(1) = n.cross(eu);
  R.col(2) = n;
  auto X = points(patch);
  X = (X * R.transpose()).rowwise() + (at + gap * n).transpose();
}

Eigen::SparseMatrix<double> tridiagonal(int n, double diag, double off) {
  std::vector<Eigen::Triplet<double>> t;
  for (int i = 0; i < n; ++i) {
    t.emplace_back(i, i, diag);
    if (i + 1 < n) {
      t.emplace_back(i, i + 1, off);
      t.emplace_back(i + 1, i, off);
    }
  }
  Eigen::SparseMatrix<double> A(n, n);
  A.setFromTriplets(t.begin(), t.end());
  return A;
}

void TempDirTest::SetUp() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  dir_ = std::filesystem::temp_directory_path() /
         ("blend-" + std::string(info->test_suite_name()) + "-" + info->name());
  std::filesystem::remove_all(dir_);
  std::filesystem::create_directories(dir_);
}

void TempDirTest::TearDown() { std::filesystem::remove_all(dir_); }

synth::Patch interior_bump_patch(synth::BumpOptions o, double margin_sigmas) {
  const std::uint64_t first = o.patch.seed;
  for (std::uint64_t seed = first;; ++seed) {
    o.patch.seed = seed;
    synth::Patch p = synth::bump_patch(o);
    bool inside = true;
    for (const auto& f : p.features)
      inside = inside && f.center.cwiseAbs().maxCoeff() <= 0.5 * o.patch.size - margin_sigmas * o.sigma;
    if (inside || seed >= first + 1000) return p;
  }
}

}  // namespace blend::test
