// Prints what VTK's HDF reader (vtkHDFReader, the reader ParaView uses for .vtkhdf) reads
// from an ImageData file: dimensions, origin, spacing and the point arrays' names from the
// file's information, then each point-data array's name, component count and values
// (%.17g, one tuple a line), where this VTK reads them safely. A program of its own,
// because VTK's reader links the serial HDF5 and drift the parallel one.
//   vtkhdf_dump FILE
#include <cstdio>

#include <vtkDataArray.h>
#include <vtkDataObject.h>
#include <vtkHDFReader.h>
#include <vtkImageData.h>
#include <vtkInformation.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkStreamingDemandDrivenPipeline.h>
#include <vtkVersionMacros.h>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: vtkhdf_dump FILE\n");
    return 2;
  }
  vtkNew<vtkHDFReader> r;
  if (!r->CanReadFile(argv[1])) {
    std::fprintf(stderr, "vtkhdf_dump: vtkHDFReader cannot read %s\n", argv[1]);
    return 1;
  }
  r->SetFileName(argv[1]);
  // The grid and the arrays' names, as the pipeline's information (no data read).
  r->UpdateInformation();
  vtkInformation* info = r->GetOutputInformation(0);
  int e[6] = {0, -1, 0, -1, 0, -1};
  double o[3] = {0, 0, 0}, h[3] = {0, 0, 0};
  info->Get(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), e);
  info->Get(vtkDataObject::ORIGIN(), o);
  info->Get(vtkDataObject::SPACING(), h);
  std::printf("dimensions %d %d %d\norigin %.17g %.17g %.17g\nspacing %.17g %.17g %.17g\n", e[1] - e[0] + 1,
              e[3] - e[2] + 1, e[5] - e[4] + 1, o[0], o[1], o[2], h[0], h[1], h[2]);
  for (int a = 0; a < r->GetNumberOfPointArrays(); ++a) std::printf("point-array %s\n", r->GetPointArrayName(a));
#if VTK_VERSION_NUMBER < VTK_VERSION_CHECK(9, 3, 0)
  // Before VTK 9.3 the reader writes past a buffer when it reads the data of an image with
  // one layer of nodes (vtkHDFReader::Read copies 6 extents into 4 entries).
  if (e[5] == e[4]) {
    std::printf("values not read: VTK %s's vtkHDFReader corrupts memory reading a 2D image\n", VTK_VERSION);
    return 0;
  }
#endif
  r->Update();
  vtkImageData* img = vtkImageData::SafeDownCast(r->GetOutputDataObject(0));
  if (!img) {
    std::fprintf(stderr, "vtkhdf_dump: %s holds no image data\n", argv[1]);
    return 1;
  }
  vtkPointData* pd = img->GetPointData();
  for (int a = 0; a < pd->GetNumberOfArrays(); ++a) {
    vtkDataArray* arr = pd->GetArray(a);
    std::printf("array %s %d %lld\n", arr->GetName(), arr->GetNumberOfComponents(), (long long)arr->GetNumberOfTuples());
    for (vtkIdType k = 0; k < arr->GetNumberOfTuples(); ++k) {
      for (int c = 0; c < arr->GetNumberOfComponents(); ++c) std::printf("%s%.17g", c ? " " : "", arr->GetComponent(k, c));
      std::printf("\n");
    }
  }
  return 0;
}
