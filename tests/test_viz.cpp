// The viewer's frames: size, not blank, the slice-grid cuts drawn where the grid
// says, a baseline image, and the cost of a frame bounded by the image, not by N.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <set>

#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPNGReader.h>
#include <vtkPointData.h>
#include <vtkUnsignedCharArray.h>

#include "drift/detail/frame.hpp"
#include "drift/viz/display.hpp"
#include "drift/viz/frame_renderer.hpp"
#include "drift/viz/viewer.hpp"
#include "helpers.hpp"

namespace drift::test {
namespace {

namespace fs = std::filesystem;

/// An RGB image read back from a PNG; pixel rows counted from the bottom.
struct Image {
  int width = 0, height = 0;
  std::vector<unsigned char> rgb;
  const unsigned char* at(int x, int y) const { return &rgb[(std::size_t(y) * width + x) * 3]; }
};

Image read_png(const std::string& path) {
  vtkNew<vtkPNGReader> r;
  r->SetFileName(path.c_str());
  r->Update();
  Image img;
  vtkImageData* d = r->GetOutput();
  int dims[3];
  d->GetDimensions(dims);
  img.width = dims[0];
  img.height = dims[1];
  auto* a = vtkUnsignedCharArray::SafeDownCast(d->GetPointData()->GetScalars());
  if (!a) return img;
  const int nc = a->GetNumberOfComponents();
  img.rgb.resize(std::size_t(img.width) * img.height * 3);
  for (vtkIdType i = 0; i < vtkIdType(img.width) * img.height; ++i)
    for (int k = 0; k < 3; ++k) img.rgb[std::size_t(i) * 3 + k] = a->GetValue(i * nc + k);
  return img;
}

bool is_cut_colour(const unsigned char* p) {
  return p[0] == viz::kCutColour[0] && p[1] == viz::kCutColour[1] && p[2] == viz::kCutColour[2];
}

class Viz : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { display_ = viz::Display::ensure(512, 512); }
  static void TearDownTestSuite() { display_.reset(); }
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("drift-viz-" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  /// A frame of a 3 x 2 grid with uneven cuts, from a real engine's particles.
  static FrameData sample_frame(const Scene& s, int nx, int ny) {
    auto e = make_engine(s, BackendKind::omp, MPI_COMM_SELF);
    e->advance(s.steps);
    FrameData f = gather_frame(*e, nx, ny, 0);
    f.px = 3;
    f.py = 2;
    f.xcuts = {0.0, 0.3, 0.55, 1.0};
    f.ycuts = {0.0, 0.4, 1.0, 0.0, 0.7, 1.0, 0.0, 0.2, 1.0};
    f.rank_counts = {100, 200, 50, 400, 300, 150};  // the even share is 200
    f.total = 1200;
    f.max_over_mean = 2.0;
    return f;
  }
  static inline std::unique_ptr<viz::Display> display_;
  fs::path dir_;
};

const char* kScene = R"(
[particles]
count = 20000
seed = 7
mean = [0.5, 0.75]
sigma = 0.08
[field]
type = "vortex"
[time]
steps = 100
)";

TEST_F(Viz, FrameHasItsSizeIsNotBlankAndShowsEveryCut) {
  const Scene s = scene(kScene);
  viz::FrameRenderer r(s, 640, 512);
  const FrameLayout& l = r.layout();
  const FrameData f = sample_frame(s, l.nx, l.ny);
  const std::string png = (dir_ / "f.png").string();
  r.render(f, png);
  const Image img = read_png(png);
  ASSERT_EQ(img.width, 640);
  ASSERT_EQ(img.height, 512);
  std::set<unsigned> colours;
  for (std::size_t i = 0; i < img.rgb.size(); i += 3)
    colours.insert(unsigned(img.rgb[i]) << 16 | unsigned(img.rgb[i + 1]) << 8 | img.rgb[i + 2]);
  EXPECT_GT(colours.size(), 200u) << "a blank or flat frame";
  const Box b = s.domain();
  // Along every cut, at points strictly inside its segment, the pixel has the line colour.
  int checked = 0;
  const auto expect_line_near = [&](double X, double Y) {
    const int x = int(std::floor(l.px(X, b))), y = int(std::floor(l.py(Y, b)));
    bool hit = false;
    for (int dy = -1; dy <= 1 && !hit; ++dy)
      for (int dx = -1; dx <= 1 && !hit; ++dx) hit = is_cut_colour(img.at(x + dx, y + dy));
    EXPECT_TRUE(hit) << "no line at domain point (" << X << ", " << Y << "), pixel (" << x << ", " << y
                     << ")";
    ++checked;
  };
  for (int c = 0; c <= f.px; ++c)
    for (double Y : {0.13, 0.5, 0.87}) expect_line_near(f.xcuts[std::size_t(c)], Y);
  for (int c = 0; c < f.px; ++c)
    for (int k = 0; k <= f.py; ++k) {
      const double X = 0.5 * (f.xcuts[std::size_t(c)] + f.xcuts[std::size_t(c) + 1]);
      expect_line_near(X, f.ycuts[std::size_t(c * (f.py + 1) + k)]);
    }
  EXPECT_EQ(checked, 4 * 3 + 3 * 3);
  // Away from the cuts, no line colour: the middle of each subdomain.
  for (int c = 0; c < f.px; ++c)
    for (int k = 0; k < f.py; ++k) {
      const double X = 0.5 * (f.xcuts[std::size_t(c)] + f.xcuts[std::size_t(c) + 1]);
      const double Y =
          0.5 * (f.ycuts[std::size_t(c * (f.py + 1) + k)] + f.ycuts[std::size_t(c * (f.py + 1) + k + 1)]);
      EXPECT_FALSE(is_cut_colour(img.at(int(l.px(X, b)), int(l.py(Y, b)))));
    }
}

TEST_F(Viz, FrameMatchesTheBaselineImage) {
  const Scene s = scene(kScene);
  viz::FrameRenderer r(s, 512, 512);
  const FrameData f = sample_frame(s, r.layout().nx, r.layout().ny);
  const std::string png = (dir_ / "f.png").string();
  r.render(f, png);
  const std::string baseline = std::string(DRIFT_DATA) + "/viz/baseline_frame.png";
  if (std::getenv("DRIFT_UPDATE_BASELINE"))
    fs::copy_file(png, baseline, fs::copy_options::overwrite_existing);
  const Image a = read_png(png), e = read_png(baseline);
  ASSERT_EQ(a.width, e.width);
  ASSERT_EQ(a.height, e.height);
  double sum = 0;
  std::size_t far = 0;
  for (std::size_t i = 0; i < a.rgb.size(); ++i) {
    const int d = std::abs(int(a.rgb[i]) - int(e.rgb[i]));
    sum += d;
    far += d > 64;
  }
  // Fonts and rasterisation may differ slightly between drivers; the picture may not.
  EXPECT_LT(sum / double(a.rgb.size()), 3.0);
  EXPECT_LT(double(far) / double(a.rgb.size()), 0.01);
}

TEST_F(Viz, AFrameOfAMillionParticlesCostsAboutWhatAThousandDo) {
  // Binning runs on the ranks' devices and only the image's bins travel, so the
  // frame's cost is the rendering of the image, whatever N is.
  double seconds[2];
  int k = 0;
  for (const char* n : {"particles.count=1000", "particles.count=1000000"}) {
    Scene s = scene(kScene, {n, "time.steps=0", "viz.every=1", "viz.width=512", "viz.height=512"});
    auto e = make_engine(s, BackendKind::omp, MPI_COMM_SELF);
    viz::Viewer v(s, dir_.string(), MPI_COMM_SELF);
    ASSERT_TRUE(v.on()) << v.status();
    v.frame(*e);  // warm-up: the first render compiles shaders
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < 3; ++i) v.frame(*e);
    seconds[k++] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / 3;
  }
  std::printf("frame: %.1f ms for 1e3 particles, %.1f ms for 1e6\n", 1e3 * seconds[0], 1e3 * seconds[1]);
  EXPECT_LT(seconds[1], 2 * seconds[0]);
}

}  // namespace
}  // namespace drift::test
