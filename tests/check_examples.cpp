// Checks the examples' outputs (tests/examples.sh), independently of drift:
//   check_examples gyre INITIAL.csv FINAL.csv T STEPS   the double gyre integrated here (RK4
//                                                       in long double, 8 x the steps)
//                                                       agrees within 1e-10
//   check_examples ids GIVEN.csv FINAL.csv              the same ids, once each
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace {

struct Row {
  unsigned long long id;
  double x, y;
};

std::vector<Row> read(const std::string& path) {
  std::ifstream in(path);
  if (!in) {
    std::fprintf(stderr, "check_examples: cannot read %s\n", path.c_str());
    std::exit(2);
  }
  std::vector<Row> rows;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (line.empty() || line.rfind("id", 0) == 0) continue;
    Row r{};
    char c1 = 0, c2 = 0;
    std::istringstream s(line);
    if (!(s >> r.id >> c1 >> r.x >> c2 >> r.y)) {
      std::fprintf(stderr, "check_examples: %s:%d: not id,x,y\n", path.c_str(), n);
      std::exit(2);
    }
    rows.push_back(r);
  }
  return rows;
}

using L = long double;
const L kPi = 3.141592653589793238462643383279502884L;

/// The double gyre (A = 0.25, eps = 0.25, omega = 2 pi).
void gyre(L x, L y, L t, L* u, L* v) {
  const L A = 0.25L, eps = 0.25L, w = 2 * kPi;
  const L a = eps * std::sin(w * t), b = 1 - 2 * a;
  const L f = a * x * x + b * x, dfdx = 2 * a * x + b;
  *u = -kPi * A * std::sin(kPi * f) * std::cos(kPi * y);
  *v = kPi * A * std::cos(kPi * f) * std::sin(kPi * y) * dfdx;
}

int check_gyre(const std::string& initial, const std::string& final_, double T, long steps) {
  const std::vector<Row> a = read(initial), b = read(final_);
  if (a.size() != b.size() || a.empty()) {
    std::fprintf(stderr, "check_examples: %zu initial and %zu final particles\n", a.size(), b.size());
    return 1;
  }
  const long n = 8 * steps;
  const L h = L(T) / n;
  double worst = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i].id != b[i].id) {
      std::fprintf(stderr, "check_examples: row %zu: id %llu against %llu\n", i, a[i].id, b[i].id);
      return 1;
    }
    L x = a[i].x, y = a[i].y;
    for (long k = 0; k < n; ++k) {
      const L t = h * k;
      L u1, v1, u2, v2, u3, v3, u4, v4;
      gyre(x, y, t, &u1, &v1);
      gyre(x + h / 2 * u1, y + h / 2 * v1, t + h / 2, &u2, &v2);
      gyre(x + h / 2 * u2, y + h / 2 * v2, t + h / 2, &u3, &v3);
      gyre(x + h * u3, y + h * v3, t + h, &u4, &v4);
      x += h / 6 * (u1 + 2 * u2 + 2 * u3 + u4);
      y += h / 6 * (v1 + 2 * v2 + 2 * v3 + v4);
    }
    worst = std::fmax(worst, double(std::hypot(x - L(b[i].x), y - L(b[i].y))));
  }
  std::printf("double gyre: %zu particles, largest distance to the independent integration %.3g\n", a.size(), worst);
  return worst <= 1e-10 ? 0 : 1;
}

int check_ids(const std::string& given, const std::string& final_) {
  std::map<unsigned long long, int> seen;
  for (const Row& r : read(given)) ++seen[r.id];
  const std::vector<Row> b = read(final_);
  for (const Row& r : b)
    if (--seen[r.id] != 0) {
      std::fprintf(stderr, "check_examples: id %llu is not in %s once\n", r.id, given.c_str());
      return 1;
    }
  for (const auto& [id, left] : seen)
    if (left != 0) {
      std::fprintf(stderr, "check_examples: id %llu of %s is missing\n", id, given.c_str());
      return 1;
    }
  std::printf("ids: %zu particles, every id of %s once\n", b.size(), given.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string mode = argc > 1 ? argv[1] : "";
  if (mode == "gyre" && argc == 6) return check_gyre(argv[2], argv[3], std::atof(argv[4]), std::atol(argv[5]));
  if (mode == "ids" && argc == 4) return check_ids(argv[2], argv[3]);
  std::fprintf(stderr, "usage: check_examples gyre INITIAL FINAL T STEPS | ids GIVEN FINAL\n");
  return 2;
}
