#include "drift/viz/frame_renderer.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include <vtkActor.h>
#include <vtkActor2D.h>
#include <vtkCamera.h>
#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkImageActor.h>
#include <vtkImageData.h>
#include <vtkImageMapper3D.h>
#include <vtkLookupTable.h>
#include <vtkNew.h>
#include <vtkPNGWriter.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkScalarBarActor.h>
#include <vtkSmartPointer.h>
#include <vtkTextActor.h>
#include <vtkTextProperty.h>
#include <vtkUnsignedCharArray.h>
#include <vtkWindowToImageFilter.h>

#include "drift/error.hpp"
#include "drift/fields.hpp"

namespace drift::viz {

struct FrameRenderer::Impl {
  Scene scene;
  vtkNew<vtkRenderWindow> window;
  vtkNew<vtkRenderer> renderer;
  vtkNew<vtkLookupTable> speed_lut;
  double vmax = 1;
};


FrameRenderer::FrameRenderer(const Scene& scene, int width, int height)
    : impl_(std::make_unique<Impl>()), layout_(layout_for(width, height, scene.domain())) {
  Impl& m = *impl_;
  m.scene = scene;
  m.window->SetOffScreenRendering(1);
  m.window->SetSize(width, height);
  m.window->SetMultiSamples(0);
  m.window->AddRenderer(m.renderer);
  m.renderer->SetBackground(0.08, 0.08, 0.10);
  // The colour range of the speed: set from each frame's speed_max (the field's largest
  // speed at the start, the same for every frame of a run).
  m.speed_lut->SetRange(0, m.vmax);
  m.speed_lut->SetHueRange(0.667, 0.0);  // blue (slow) to red (fast)
  m.speed_lut->SetSaturationRange(0.75, 0.75);
  m.speed_lut->SetValueRange(0.35, 0.55);  // dim, so that the particles stand out
  m.speed_lut->Build();
}

FrameRenderer::~FrameRenderer() = default;

void FrameRenderer::render(const FrameData& f, const std::string& png) {
  Impl& m = *impl_;
  const Box b = f.box;
  const FrameLayout& l = layout_;
  vtkRenderer* ren = m.renderer;
  ren->RemoveAllViewProps();

  // Background and particles in one image over the domain, one texel per density bin:
  // the field's speed from the lookup table, the density on a log scale over it.
  const int nx = f.width, ny = f.height;
  std::uint64_t most = 0;
  for (auto c : f.density) most = std::max(most, c);
  const double log_most = std::log(double(std::max<std::uint64_t>(most, 2)));
  vtkNew<vtkImageData> image;
  image->SetDimensions(nx, ny, 1);
  image->SetSpacing((b.hi_x - b.lo_x) / nx, (b.hi_y - b.lo_y) / ny, 1);
  image->SetOrigin(b.lo_x + 0.5 * (b.hi_x - b.lo_x) / nx, b.lo_y + 0.5 * (b.hi_y - b.lo_y) / ny, 0);
  vtkNew<vtkUnsignedCharArray> rgb;
  rgb->SetNumberOfComponents(3);
  rgb->SetNumberOfTuples(vtkIdType(nx) * ny);
  if (f.speed.size() != f.density.size()) throw Error("frame: the speed and density images differ in size", 3);
  if (f.speed_max != m.vmax) {
    m.vmax = f.speed_max;
    m.speed_lut->SetRange(0, m.vmax);
    m.speed_lut->Build();
  }
  {
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        double c[3];
        m.speed_lut->GetColor(f.speed[std::size_t(j) * nx + i], c);
        const std::uint64_t n = f.density[std::size_t(j) * nx + i];
        if (n > 0) {
          // log density: orange for one particle, white at the fullest pixel.
          const double u = std::log(double(n)) / log_most, a = 0.9;
          const double d[3] = {1.0, 0.55 + 0.45 * u, 0.15 + 0.85 * u};
          for (int k = 0; k < 3; ++k) c[k] = (1 - a) * c[k] + a * d[k];
        }
        unsigned char px[3];
        for (int k = 0; k < 3; ++k) px[k] = (unsigned char)std::lround(std::clamp(c[k], 0.0, 1.0) * 254.0);
        rgb->SetTypedTuple(vtkIdType(j) * nx + i, px);
      }
  }
  image->GetPointData()->SetScalars(rgb);
  vtkNew<vtkImageActor> image_actor;
  image_actor->GetMapper()->SetInputData(image);
  image_actor->InterpolateOff();
  ren->AddActor(image_actor);

  // The subdomains: translucent quads tinted by load (blue below the even share, red
  // above), and their outlines on top.
  vtkNew<vtkPoints> pts;
  vtkNew<vtkCellArray> quads, lines;
  vtkNew<vtkUnsignedCharArray> tint;
  tint->SetNumberOfComponents(4);
  const int P = f.px * f.py;
  const double mean = P > 0 ? double(f.total) / P : 0;
  for (int r = 0; r < P; ++r) {
    const int col = r / f.py, row = r % f.py;
    const double x0 = f.xcuts[col], x1 = f.xcuts[col + 1];
    const double y0 = f.ycuts[col * (f.py + 1) + row], y1 = f.ycuts[col * (f.py + 1) + row + 1];
    const vtkIdType q[4] = {pts->InsertNextPoint(x0, y0, 0.01), pts->InsertNextPoint(x1, y0, 0.01),
                            pts->InsertNextPoint(x1, y1, 0.01), pts->InsertNextPoint(x0, y1, 0.01)};
    quads->InsertNextCell(4, q);
    const double load = mean > 0 ? double(f.rank_counts[std::size_t(r)]) / mean : 1.0;
    const double d = std::min(1.0, std::fabs(load - 1.0));
    unsigned char c[4] = {255, 255, 255, (unsigned char)std::lround(70 * d)};
    if (load > 1) c[1] = c[2] = (unsigned char)std::lround(255 * (1 - d));
    if (load < 1) c[0] = c[1] = (unsigned char)std::lround(255 * (1 - d));
    tint->InsertNextTypedTuple(c);
  }
  vtkNew<vtkPolyData> boxes;
  boxes->SetPoints(pts);
  boxes->SetPolys(quads);
  boxes->GetCellData()->SetScalars(tint);
  vtkNew<vtkPolyDataMapper> box_mapper;
  box_mapper->SetInputData(boxes);
  box_mapper->SetColorModeToDirectScalars();
  box_mapper->SetScalarModeToUseCellData();
  vtkNew<vtkActor> box_actor;
  box_actor->SetMapper(box_mapper);
  box_actor->GetProperty()->LightingOff();
  ren->AddActor(box_actor);

  vtkNew<vtkPoints> lpts;
  for (int r = 0; r < P; ++r) {
    const int col = r / f.py, row = r % f.py;
    const double x0 = f.xcuts[col], x1 = f.xcuts[col + 1];
    const double y0 = f.ycuts[col * (f.py + 1) + row], y1 = f.ycuts[col * (f.py + 1) + row + 1];
    const vtkIdType a = lpts->InsertNextPoint(x0, y0, 0.02), bb = lpts->InsertNextPoint(x1, y0, 0.02),
                    c = lpts->InsertNextPoint(x1, y1, 0.02), d = lpts->InsertNextPoint(x0, y1, 0.02);
    const vtkIdType loop[5] = {a, bb, c, d, a};
    lines->InsertNextCell(5, loop);
  }
  vtkNew<vtkPolyData> outline;
  outline->SetPoints(lpts);
  outline->SetLines(lines);
  vtkNew<vtkPolyDataMapper> line_mapper;
  line_mapper->SetInputData(outline);
  line_mapper->ScalarVisibilityOff();
  vtkNew<vtkActor> line_actor;
  line_actor->SetMapper(line_mapper);
  line_actor->GetProperty()->LightingOff();
  line_actor->GetProperty()->SetColor(kCutColour[0] / 255.0, kCutColour[1] / 255.0, kCutColour[2] / 255.0);
  line_actor->GetProperty()->SetLineWidth(2);
  ren->AddActor(line_actor);

  // The colour bar of the speed and the text line.
  vtkNew<vtkScalarBarActor> bar;
  bar->SetLookupTable(m.speed_lut);
  bar->SetTitle("speed");
  bar->SetNumberOfLabels(5);
  bar->SetPosition(0.84, 0.10);
  bar->SetWidth(0.12);
  bar->SetHeight(0.78);
  bar->GetTitleTextProperty()->SetColor(1, 1, 1);
  bar->GetLabelTextProperty()->SetColor(1, 1, 1);
  ren->AddActor2D(bar);
  char text[256];
  std::snprintf(text, sizeof text, "step %lld   t = %.4g   N = %llu   ranks = %d (%d x %d)   max/mean = %.3f",
                static_cast<long long>(f.step), f.t, static_cast<unsigned long long>(f.total), P, f.px, f.py,
                f.max_over_mean);
  vtkNew<vtkTextActor> label;
  label->SetInput(text);
  label->SetPosition(0.04 * l.width, 0.935 * l.height);
  label->GetTextProperty()->SetFontSize(std::max(10, l.height / 45));
  label->GetTextProperty()->SetColor(1, 1, 1);
  ren->AddActor2D(label);
  vtkNew<vtkTextActor> legend;
  legend->SetInput(
      "particles: density, log scale (orange = 1, white = fullest pixel); boxes: ranks, red = above "
      "the even share, blue = below");
  legend->SetPosition(0.04 * l.width, 0.012 * l.height);
  legend->GetTextProperty()->SetFontSize(std::max(8, l.height / 70));
  legend->GetTextProperty()->SetColor(0.85, 0.85, 0.85);
  ren->AddActor2D(legend);

  // A parallel camera that puts the domain exactly where the layout says.
  vtkCamera* cam = ren->GetActiveCamera();
  cam->ParallelProjectionOn();
  const double cx = b.lo_x + (0.5 * l.width - l.x0) / l.scale,
               cy = b.lo_y + (0.5 * l.height - l.y0) / l.scale;
  cam->SetFocalPoint(cx, cy, 0);
  cam->SetPosition(cx, cy, 10);
  cam->SetViewUp(0, 1, 0);
  cam->SetParallelScale(0.5 * l.height / l.scale);
  cam->SetClippingRange(1, 20);
  m.window->Render();

  vtkNew<vtkWindowToImageFilter> grab;
  grab->SetInput(m.window);
  grab->SetInputBufferTypeToRGB();
  grab->ReadFrontBufferOff();
  grab->Update();
  vtkNew<vtkPNGWriter> writer;
  const std::string tmp = png + ".tmp.png";
  writer->SetFileName(tmp.c_str());
  writer->SetInputConnection(grab->GetOutputPort());
  writer->Write();
  std::error_code ec;
  if (writer->GetErrorCode() != 0 || !std::filesystem::exists(tmp, ec)) {
    std::filesystem::remove(tmp, ec);
    throw Error("cannot write frame '" + png + "'", 3);
  }
  std::filesystem::rename(tmp, png, ec);
  if (ec) throw Error("cannot write frame '" + png + "': " + ec.message(), 3);
}

}  // namespace drift::viz
