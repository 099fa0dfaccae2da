// Baking a Maskle from an already rigged hero face (docs/algorithms/bake.md): the artist's rig is
// authored once on a face and carried to every other face through the Maskle.
#pragma once
#include <string>
#include <vector>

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

// One more rigged face for bake_average.
struct BakeFace {
  SkinnedMesh gold;       // the rigged face, its joints named like the first face's
  TriMesh face;           // gold's mesh as the fit reads it (world space, with normals, the same vertices)
  MarkerIndices markers;  // indices into face.positions
  std::string file;       // names the face in errors
};

// Adds the rigs of more faces to `base`, a Maskle baked from one face (bake_from_face or
// bake_onto_template): each face is fitted with `base` and its weights sampled onto the fitted
// mask's vertices as bake_onto_template does. The weight row of a mask vertex is the mean of base's
// row and the faces' rows (the mask's vertices are its parameterisation), renormalised; each joint
// is the mean of base's joint and the faces' joints carried into base's frame by their anchors on
// the fitted mask, re-anchored on base. The mask, landmarks, tongue, joint order and joint tree
// stay base's. No faces: base unchanged. Throws Error(input, face.file, "skins") when a face's
// joints are not base's joint names, and what fit_face throws for a face that cannot be fitted.
Maskle bake_average(const Maskle& base, const std::vector<BakeFace>& faces, const FitOptions& fit_options);

}  // namespace maskle
