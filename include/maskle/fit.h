// The whole Maskle pipeline (paper 3.2 and 3.3): placement, shrinking or registration, bones,
// weight transfer, smoothing. FitOptions -> FitResult with per-stage statistics.
#pragma once
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "maskle/envelope.h"
#include "maskle/gltf_io.h"
#include "maskle/maskle_asset.h"
#include "maskle/markers.h"
#include "maskle/placement.h"
#include "maskle/register.h"
#include "maskle/shrink.h"
#include "maskle/smooth.h"
#include "maskle/transfer.h"

namespace maskle {

enum class Method {
  maskle,  // default: placement on the face, shrink, non-rigid registration, robust transfer
  paper,   // the paper exactly: placement in front, shrinking with collision freeze, rays + Shepard
};
enum class TransferKind {
  rays,      // Maskle weight transfer (paper 3.3)
  envelope,  // envelope baseline with the same re-created bones
};

struct FitOptions {
  Method method = Method::maskle;
  TransferKind transfer = TransferKind::rays;
  PlacementOptions placement;
  ShrinkOptions shrink;
  RegisterOptions registration;
  TransferOptions transfer_options;
  SmoothOptions smooth;
  EnvelopeOptions envelope;
  // Fill FitResult::dense_weights (#V x #J floats). Callers that only write the rig turn it off:
  // at millions of vertices it is the largest array of the run (docs/performance.md).
  bool keep_dense_weights = true;
};

// The options of a method: the stage settings it decides (placement in front or on the face,
// shrinking or registration, Shepard or barycentric, robust transfer on or off, smoothing).
// Callers start from these and override single settings.
FitOptions fit_options_for(Method method);

// One pipeline stage as reported by -v and --report.
struct StageReport {
  std::string name;
  double seconds = 0.0;
  std::vector<std::pair<std::string, double>> counts;  // name -> value, in order
};

struct FitResult {
  FaceRig rig;                              // joints + finished skin weights, ready to write
  std::vector<float> dense_weights;         // #V x #J (face vertices, unwelded order); empty when
                                            // FitOptions::keep_dense_weights is off
  std::vector<glm::vec3> fitted_mask;       // the mask's fitted vertices, world space
  Placement placement;
  std::vector<StageReport> stages;
  std::vector<std::string> warnings;        // e.g. "shrinking stopped at the iteration bound"
};

// Progress callback: stage name and fraction done (0..1). May be empty.
using Progress = std::function<void(const std::string& stage, double fraction)>;

// Runs the pipeline on `face` with markers (indices into face.mesh.positions).
// Throws Error(fit) when the Maskle cannot be fitted (degenerate placement, nothing weighted).
FitResult fit_face(const FaceScene& face, const MarkerIndices& markers, const Maskle& maskle,
                   FitOptions options, const Progress& progress = {});

}  // namespace maskle

namespace maskle {

// Limits the worker threads of the parallel stages while the returned handle lives (0 = all
// cores). Results are byte-identical whatever the count.
std::shared_ptr<void> limit_threads(int threads);

}  // namespace maskle
