// Baking a Maskle from an already rigged hero face (docs/algorithms/bake.md): the artist's rig is
// authored once on a face and carried to every other face through the Maskle.
#pragma once
#include <string>

#include "maskle/fit.h"
#include "maskle/markers.h"
#include "maskle/maskle_asset.h"
#include "maskle/mesh.h"
#include "maskle/rig.h"

namespace maskle {

struct BakeOptions {
  // Without a template Maskle: the mask is cut from the gold face itself, the vertices with any
  // non-root weight plus this many rings of edge neighbours (weights fading to the root there).
  int margin_rings = 2;
  std::string name = "baked";
};

// Cuts a Maskle out of the rigged face `gold`: its region of facial weights (+ margin rings and the
// markers' neighbourhoods), the gold weights at its vertices, its joints as anchors, the markers
// as landmarks, the mouth interior (vertices behind the mouth slit) as tongue.
Maskle bake_from_face(const SkinnedMesh& gold, const MarkerIndices& markers, const BakeOptions& options,
                      const std::string& gold_file);

// Fits `templ` onto the rigged face with the fit pipeline (fit_options) and samples the face's
// weights onto the fitted mask's vertices (closest point, barycentric); joints become anchors on
// the fitted mask. `gold_face` is the gold's mesh as the fit reads it (world space, with normals,
// the same vertices as gold.mesh). The result is in the gold face's frame.
Maskle bake_onto_template(const SkinnedMesh& gold, const TriMesh& gold_face, const MarkerIndices& markers,
                          const Maskle& templ, const FitOptions& fit_options, const std::string& gold_file);

}  // namespace maskle
