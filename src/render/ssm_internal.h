// What the two meshers and the rest of src/render/ share (host side, no CUDA header).
#pragma once
#include <memory>
#include <string>

#include "ssm_math.h"
#include "swsph/mesh.hpp"

namespace swsph {
namespace ssm {

View make_view(const Camera& cam, const MeshParams& mp);
Grid make_grid(const Camera& cam, const MeshParams& mp);
// z_max of a meshing: zmax_ratio times the largest splat radius.
float zmax_of(const MeshPoints& pts, const MeshParams& mp);
// Checks the inputs (sizes, image size, parameters); throws swsph::Error.
void check_inputs(const MeshPoints& pts, const Camera& cam, const MeshParams& mp);
// What one meshing needs: the checked inputs' view, grid and z_max.
struct Setup {
  View view;
  Grid grid;
  float zmax;
};
Setup prepare(const MeshPoints& pts, const Camera& cam, const MeshParams& mp);
// The 256-entry marching-squares table, built once from build_cell_case.
const CellCase* cell_case_table();

std::unique_ptr<Mesher> make_cpu_mesher();
#if defined(SWSPH_WITH_CUDA)
std::unique_ptr<Mesher> make_cuda_mesher();  // throws swsph::Error without a usable device
std::string cuda_mesher_reason();           // "" when a device is usable
#endif

}  // namespace ssm
}  // namespace swsph
