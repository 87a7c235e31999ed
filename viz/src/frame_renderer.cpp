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
#include <vtkPolyDataMapper2D.h>
#include <vtkProperty2D.h>
#include <vtkProperty.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkScalarBarActor.h>
#include <vtkSmartPointer.h>
#include <vtkTextActor.h>
#include <vtkTextProperty.h>
#include <vtkUnsignedCharArray.h>
#include <vtkWindowToImageFilter.h>

#include "drift/detail/palette.hpp"
#include "drift/error.hpp"
#include "drift/fields.hpp"

namespace drift::viz {

namespace {
constexpr double kDim = 0.8;  // the field's colours, times this
/// Each rank's particles over the even share, as bars in the frame's lower right corner,
/// with a line at 1 (the even share) and the largest value named.
void add_load_bars(vtkRenderer* ren, const FrameData& f, const FrameLayout& l, int font) {
  const int P = f.px * f.py;
  if (P < 1 || f.rank_counts.size() < std::size_t(P)) return;
  const double mean = double(f.total) / P;
  double top = 2;  // the bars' scale: up to 2 x the even share, or the largest load
  std::vector<double> load(std::size_t(P), 1.0);
  for (int r = 0; r < P; ++r) {
    load[std::size_t(r)] = mean > 0 ? double(f.rank_counts[std::size_t(r)]) / mean : 1.0;
    top = std::max(top, load[std::size_t(r)]);
  }
  const double x0 = 0.83 * l.width, x1 = 0.97 * l.width, y0 = 0.08 * l.height, y1 = 0.30 * l.height;
  vtkNew<vtkPoints> pts;
  vtkNew<vtkCellArray> quads, lines;
  const double w = (x1 - x0) / P, gap = w > 3 ? 1 : 0;
  for (int r = 0; r < P; ++r) {
    const double a = x0 + r * w, b = a + w - gap, h = y0 + (y1 - y0) * load[std::size_t(r)] / top;
    const vtkIdType q[4] = {pts->InsertNextPoint(a, y0, 0), pts->InsertNextPoint(b, y0, 0),
                            pts->InsertNextPoint(b, h, 0), pts->InsertNextPoint(a, h, 0)};
    quads->InsertNextCell(4, q);
  }
  const double even = y0 + (y1 - y0) / top;
  const vtkIdType e[2] = {pts->InsertNextPoint(x0 - 4, even, 0), pts->InsertNextPoint(x1 + 4, even, 0)};
  lines->InsertNextCell(2, e);
  const vtkIdType axis[2] = {pts->InsertNextPoint(x0 - 4, y0, 0), pts->InsertNextPoint(x1 + 4, y0, 0)};
  lines->InsertNextCell(2, axis);
  for (auto* cells : {quads.GetPointer(), lines.GetPointer()}) {
    vtkNew<vtkPolyData> pd;
    pd->SetPoints(pts);
    if (cells == quads.GetPointer())
      pd->SetPolys(cells);
    else
      pd->SetLines(cells);
    vtkNew<vtkPolyDataMapper2D> mapper;
    mapper->SetInputData(pd);
    vtkNew<vtkActor2D> actor;
    actor->SetMapper(mapper);
    if (cells == quads.GetPointer())
      actor->GetProperty()->SetColor(0.70, 0.72, 0.78);
    else
      actor->GetProperty()->SetColor(1, 1, 1);
    actor->GetProperty()->SetLineWidth(1.5);
    ren->AddActor2D(actor);
  }
  const auto text = [&](const std::string& s, double x, double y, int justify) {
    vtkNew<vtkTextActor> t;
    t->SetInput(s.c_str());
    t->SetPosition(x, y);
    t->GetTextProperty()->SetFontSize(std::max(6, font - 2));
    t->GetTextProperty()->SetColor(0.9, 0.9, 0.9);
    t->GetTextProperty()->SetJustification(justify);
    t->GetTextProperty()->SetVerticalJustificationToCentered();
    ren->AddActor2D(t);
  };
  if (l.width >= 480 && l.height >= 360) {  // no room for the title on small frames
    text("particles per rank", x0, y1 + 0.04 * l.height, VTK_TEXT_LEFT);
    text("/ even share", x0, y1 + 0.015 * l.height, VTK_TEXT_LEFT);
  }
  text("1", x0 - 6, even, VTK_TEXT_RIGHT);
  char top_label[32];
  std::snprintf(top_label, sizeof top_label, "%.2g", top);
  text(top_label, x0 - 6, y1, VTK_TEXT_RIGHT);
}

}  // namespace

struct FrameRenderer::Impl {
  Scene scene;
  vtkNew<vtkRenderWindow> window;
  vtkNew<vtkRenderer> renderer;
  vtkNew<vtkLookupTable> speed_lut;
  vtkNew<vtkLookupTable> attribute_lut;  ///< viz.color_by's colours (kPlasma), over each frame's range
  double vmax = 1;
};

namespace {
/// A piecewise-linear colour map of 9 control points into `lut`'s 256 colours, times `dim`.
void fill_lut(vtkLookupTable* lut, const double (&points)[9][4], double dim) {
  lut->SetNumberOfTableValues(256);
  for (int i = 0; i < 256; ++i) {
    const double u = i / 255.0;
    int k = 0;
    while (k < 7 && points[k + 1][0] < u) ++k;
    const double* a = points[k];
    const double* c = points[k + 1];
    const double w = (u - a[0]) / (c[0] - a[0]);
    lut->SetTableValue(i, dim * ((1 - w) * a[1] + w * c[1]), dim * ((1 - w) * a[2] + w * c[2]),
                       dim * ((1 - w) * a[3] + w * c[3]), 1.0);
  }
}
}  // namespace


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
  // Viridis (perceptually uniform), a little dimmed so that the particles stand out.
  fill_lut(m.speed_lut, detail::kViridis, kDim);
  m.speed_lut->SetRange(0, m.vmax);
  fill_lut(m.attribute_lut, detail::kPlasma, 1.0);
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
  }
  const bool by_attribute = !f.color_by.empty();
  if (by_attribute && f.attribute.size() != f.density.size())
    throw Error("frame: the attribute and density images differ in size", 3);
  if (by_attribute) m.attribute_lut->SetRange(f.attribute_lo, f.attribute_hi);
  {
    // The tables' 256 colours once, then a plain index per pixel (GetColor per pixel
    // was a tenth of a 1024² frame).
    double table[256][4], attribute[256][4];  // rgba: GetTableValue writes four
    for (int k = 0; k < 256; ++k) m.speed_lut->GetTableValue(k, table[k]);
    for (int k = 0; k < 256; ++k) m.attribute_lut->GetTableValue(k, attribute[k]);
    const double scale = m.vmax > 0 ? 256.0 / m.vmax : 0.0;
    const double ascale = 256.0 / (f.attribute_hi - f.attribute_lo);
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const double v = f.speed[std::size_t(j) * nx + i] * scale;
        const int k = v >= 255.0 ? 255 : v > 0 ? int(v) : 0;
        double c[3] = {table[k][0], table[k][1], table[k][2]};
        if (by_attribute) {  // the speed in grey, so that only the particles have colour
          const double g = 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
          c[0] = c[1] = c[2] = 0.6 * g;
        }
        const std::uint64_t n = f.density[std::size_t(j) * nx + i];
        if (n > 0 && by_attribute) {
          // the attribute's mean in the pixel, from the plasma table over the frame's range.
          const double a = (f.attribute[std::size_t(j) * nx + i] - f.attribute_lo) * ascale;
          const int q = a >= 255.0 ? 255 : a > 0 ? int(a) : 0;
          for (int k = 0; k < 3; ++k) c[k] = attribute[q][k];
        } else if (n > 0) {
          // log density: the particle red for one particle, towards white at the fullest pixel.
          const double u = std::log(double(n)) / log_most;
          for (int k = 0; k < 3; ++k) c[k] = detail::kParticleRgb[k] + 0.8 * u * (1 - detail::kParticleRgb[k]);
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

  // The subdomains' outlines; their loads in the bars at the right (load_bars).
  vtkNew<vtkCellArray> lines;
  const int P = f.px * f.py;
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

  // The colour bar of the speed (upper right), the loads (lower right), the text lines.
  // Text that fits: smaller fonts and shorter lines on small frames.
  const bool compact = l.width < 480 || l.height < 360;
  const int font = std::max(compact ? 7 : 10, std::min(l.height / 45, l.width / 60));
  // With viz.color_by the bar is the attribute's (the speed is then the grey background).
  vtkNew<vtkScalarBarActor> bar;
  bar->SetLookupTable(by_attribute ? m.attribute_lut.GetPointer() : m.speed_lut.GetPointer());
  bar->SetTitle("");  // the title as a text of its own above the bar: VTK's overlaps the top label
  bar->SetNumberOfLabels(5);
  bar->SetLabelFormat(by_attribute ? "%.3g" : "%.2f");
  bar->SetPosition(0.83, 0.42);
  bar->SetWidth(0.14);
  bar->SetHeight(0.45);
  bar->UnconstrainedFontSizeOn();
  for (vtkTextProperty* tp : {bar->GetTitleTextProperty(), bar->GetLabelTextProperty()}) {
    tp->SetColor(1, 1, 1);
    tp->BoldOff();
    tp->ItalicOff();
    tp->ShadowOff();
    tp->SetFontSize(font);
  }
  ren->AddActor2D(bar);
  vtkNew<vtkTextActor> bar_title;
  bar_title->SetInput(by_attribute ? f.color_by.c_str() : "speed");
  bar_title->SetPosition(0.83 * l.width, 0.92 * l.height);
  bar_title->GetTextProperty()->SetFontSize(font);
  bar_title->GetTextProperty()->SetColor(1, 1, 1);
  ren->AddActor2D(bar_title);
  add_load_bars(ren, f, l, font);
  char text[256];
  if (compact)
    std::snprintf(text, sizeof text, "step %lld  t = %.4g  N = %llu  max/mean %.2f", static_cast<long long>(f.step),
                  f.t, static_cast<unsigned long long>(f.total), f.max_over_mean);
  else
    std::snprintf(text, sizeof text, "step %lld   t = %.4g   N = %llu   ranks = %d (%d x %d)   max/mean = %.3f",
                  static_cast<long long>(f.step), f.t, static_cast<unsigned long long>(f.total), P, f.px, f.py,
                  f.max_over_mean);
  vtkNew<vtkTextActor> label;
  label->SetInput(text);
  label->SetPosition(0.04 * l.width, 0.935 * l.height);
  label->GetTextProperty()->SetFontSize(font);
  label->GetTextProperty()->SetColor(1, 1, 1);
  ren->AddActor2D(label);
  vtkNew<vtkTextActor> legend;
  const std::string by_legend =
      compact ? "particles: " + f.color_by + "   grey: speed   white: subdomains"
              : "particles: " + f.color_by + " (mean per pixel)   grey: the field's speed   white: subdomains";
  legend->SetInput(by_attribute ? by_legend.c_str()
                   : compact    ? "red: particles   white: subdomains"
                                : "red: particles, lighter where denser (log scale)   white: subdomains");
  legend->SetPosition(0.04 * l.width, 0.012 * l.height);
  legend->GetTextProperty()->SetFontSize(std::max(compact ? 6 : 8, std::min(l.height / 65, l.width / 90)));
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
  writer->SetCompressionLevel(1);  // zlib's fastest: level 5 took a third of a 1024² frame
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
