// Screen Space Meshes (Mueller, Schirm, Duthaler 2007; docs/paper.md §5): the particles of a step (2D
// surface points, 3D particles, ghosts) seen by a camera become a triangle mesh of the visible
// water surface in world coordinates. CPU and CUDA meshers behind one interface
// (create_mesher), sharing the per-cell math of src/render/ssm_math.h. Also: camera helpers,
// OBJ/PLY mesh output and a small software renderer that writes shaded PNG pictures.
// The algorithm, its parameters and the pictures: docs/rendering.md.
#pragma once
#include "swsph/export.h"
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "swsph/scene.hpp"
#include "swsph/solver.hpp"

namespace swsph {

// ---------------------------------------------------------------------------------------------
// Camera: pinhole, pixel coordinates u to the right and v downwards (pixel centres at k + 0.5
// are not special: pixel (0, 0) is the image's top-left corner), depth = distance along the
// viewing direction (view-space z). World "up" is +y.

struct CameraFrame {
  std::array<float, 3> eye, right, up, forward;  // orthonormal; right x up = -forward
  float focal_px;                                // focal length in pixels
  float cx, cy;                                  // principal point (image centre), px
  int width, height;
};
SWSPH_API CameraFrame camera_frame(const Camera& cam);
// World point -> pixel (u, v) and depth. False when the point is not in front of the camera.
SWSPH_API bool project_point(const Camera& cam, const std::array<float, 3>& p, float* u, float* v,
                   float* depth);
// The same camera as 4 x 4 matrices, column-major, in the OpenGL convention, for an engine that
// draws its own geometry over the pictures: view (world to a right-handed view space looking down
// -z) and projection (to clip space, depth near..far mapped to -1..1; pixel u = (x_ndc + 1) W / 2,
// v = (1 - y_ndc) H / 2 reproduce project_point). projection_matrix throws unless 0 < near < far.
SWSPH_API std::array<float, 16> view_matrix(const Camera& cam);
SWSPH_API std::array<float, 16> projection_matrix(const Camera& cam, float near_depth,
                                                  float far_depth);
// Pixel (u, v) at a depth -> world point.
SWSPH_API std::array<float, 3> unproject_pixel(const Camera& cam, float u, float v, float depth);
// An elevated three-quarter view framing the scene's domain (used when the scene gives none).
SWSPH_API Camera default_camera(const Scene& scene);
// The scene's camera when given, else default_camera.
SWSPH_API Camera scene_camera(const Scene& scene);

// ---------------------------------------------------------------------------------------------
// Parameters of the mesher (Params' ssm_* values; docs/references.md section 8).

struct SWSPH_API MeshParams {
  float grid_px = 2.0f;        // depth grid spacing h, px
  float zmax_ratio = 1.8f;     // depth-jump threshold z_max in units of the largest splat radius
  int filter_passes = 1;       // passes of the separable binomial depth filter
  int filter_radius = 2;       // taps each side: binomial weights C(2 r, r + k), r = 2: 1 4 6 4 1
  int silhouette_passes = 3;   // smoothing passes over silhouette vertices
  float near_depth = 1e-3f;    // particles closer than this to the camera plane are skipped
  static MeshParams from_params(const Params& p);
};

// Splat spheres: xyz (3 floats per point) with one radius per point (world units). The radius
// is the splat radius, already scaled by ssm_radius_ratio where the points come from a step.
// An optional tag per point (empty: all 0) comes out per vertex as the tag of the splat seen
// there (Mesh::tags); snapshot_points tags 3D particles 1 and 2D points and ghosts 0, so the
// renderer can whiten splashes.
struct MeshPoints {
  std::vector<float> xyz;
  std::vector<float> radius;
  std::vector<float> tag;
  size_t size() const { return radius.size(); }
  void add(float x, float y, float z, float r, float t = 0.0f);
  // A group of n points, one radius and one tag for all.
  void add_group(const float* x, const float* y, const float* z, size_t n, float r,
                 float y_offset = 0.0f, float t = 0.0f);
};

// Splat radii of a step's particles:
// - 2D surface points: at least r = ssm_radius_ratio * max(r2D, spacing_2d), so a lattice sheet
//   is closed from any view (the diagonal gap of a square lattice is spacing / sqrt 2), growing
//   with the particle's footprint sqrt(m / (rho0 h)) (the area its water covers: where the layer
//   spreads and thins, neighbours move apart) up to kMaxFootprintRatio r. Centres sit r below the
//   surface point, so the top of each splat is the water surface y = h + H.
// - ghosts (displaced surface points): r, likewise lowered.
// - 3D particles: r = ssm_radius_ratio * spacing_3d / 2, at their positions.
constexpr float kMaxFootprintRatio = 1.6f;
SWSPH_API float splat_radius_2d(const Params& p);
SWSPH_API float splat_radius_2d(const Params& p, float mass, float depth);  // with the footprint
SWSPH_API float splat_radius_3d(const Params& p);
SWSPH_API MeshPoints snapshot_points(const Snapshot& s, const Params& p, bool with_ghosts = true);

// ---------------------------------------------------------------------------------------------
// Output of one meshing: world-space vertices with unit normals (facing the camera) and
// triangles (three indices each, counter-clockwise seen from the camera).

struct Mesh {
  std::vector<float> positions;   // 3 per vertex
  std::vector<float> normals;     // 3 per vertex
  std::vector<uint32_t> indices;  // 3 per triangle
  std::vector<float> tags;        // 1 per vertex: the tag of the splat visible there (max of ties)
  size_t vertex_count() const { return positions.size() / 3; }
  size_t triangle_count() const { return indices.size() / 3; }
};

// The depth grid after smoothing: nx x ny nodes, node (i, j) at pixel (i h, j h); depth is the
// view depth of the visible splat surface, +infinity where no splat covers the node.
struct SWSPH_API DepthGrid {
  int nx = 0, ny = 0;
  float spacing_px = 0;
  std::vector<float> depth;
  bool covered(int i, int j) const;
};

struct MeshStats {
  int nx = 0, ny = 0;              // depth grid
  long points = 0;                 // splats drawn (in front of the camera)
  long node_vertices = 0, edge_vertices = 0;
  long silhouette_edges = 0;       // edges between a covered and an uncovered node
  long jump_edges = 0;             // edges between covered nodes with a depth jump > z_max
  double seconds = 0;              // wall time of the last mesh() call (with transfers)
  double device_seconds = 0;       // CUDA: device time from upload to the last kernel (events)
};

class SWSPH_API Mesher {
 public:
  virtual ~Mesher() = default;
  virtual std::string name() const = 0;  // "cpu" or "cuda"
  // Meshes the visible surface of the splats as seen by `cam` (cam.width x cam.height px) into
  // `out` (its arrays are reused: a caller meshing every step keeps one Mesh).
  virtual void mesh(const MeshPoints& points, const Camera& cam, const MeshParams& params,
                    Mesh* out) = 0;
  Mesh mesh(const MeshPoints& points, const Camera& cam, const MeshParams& params) {
    Mesh m;
    mesh(points, cam, params, &m);
    return m;
  }
  // The last call's smoothed depth grid (host copy; the CUDA mesher copies it on request).
  virtual DepthGrid depth_grid() const = 0;
  virtual MeshStats stats() const = 0;
};

// "cpu", "cuda" (throws swsph::Error where no usable device or no CUDA build) or "auto".
SWSPH_API std::unique_ptr<Mesher> create_mesher(const std::string& backend = "cpu");
// Why the CUDA mesher is not available ("" when it is).
SWSPH_API std::string cuda_mesher_unavailable_reason();

// Mesh files: Wavefront OBJ (v, vn, f) and binary little-endian PLY (x y z nx ny nz, faces).
SWSPH_API void write_mesh_obj(const std::string& path, const Mesh& m);
SWSPH_API void write_mesh_ply(const std::string& path, const Mesh& m);

// ---------------------------------------------------------------------------------------------
// Pictures: a z-buffer software rasterizer. Terrain (from the scene's height function over the
// domain) and obstacles (boxes and cylinders up to their tops) with diffuse shading under a sky
// gradient, then the water mesh: a Schlick-Fresnel blend of the reflected sky and a deep-water
// colour over the terrain behind it, plus a specular highlight.

struct RenderOptions {
  int supersample = 2;     // samples per pixel along each axis (box-filtered down)
  bool draw_water = true;
  float splash_white = 0.45f;  // how far water of tag 1 (3D particles) is blended to foam white
  int normal_passes = 3;       // passes averaging each vertex normal with its mesh neighbours
                               // (shading only: hides the splats' dimples; never crosses a jump)
};

struct Image {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;  // 3 bytes per pixel, rows top to bottom
  // A matte for compositing, one byte per pixel: 0 sky, 1 terrain or obstacle, 2 water (what the
  // pixel's centre sample shows).
  std::vector<uint8_t> mask;
};

SWSPH_API Image render_image(const Mesh& water, const Scene& scene, const Camera& cam,
                   const RenderOptions& opt = {});
SWSPH_API void write_png(const std::string& path, const Image& img);
// render_image + write_png.
SWSPH_API void render_png(const std::string& path, const Mesh& water, const Scene& scene, const Camera& cam,
                const RenderOptions& opt = {});

}  // namespace swsph
