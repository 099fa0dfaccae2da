// The whole Maskle pipeline (paper 3.2 and 3.3): placement, shrinking or registration, bones,
// weight transfer, smoothing. FitOptions -> FitResult with per-stage statistics.
#pragma once
#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "maskle/envelope.h"
#include "maskle/markers.h"
#include "maskle/maskle_asset.h"
#include "maskle/mesh.h"
#include "maskle/placement.h"
#include "maskle/register.h"
#include "maskle/rig.h"
#include "maskle/shrink.h"
#include "maskle/smooth.h"
#include "maskle/transfer.h"

namespace maskle {

enum class Method {
  maskle,  // default: placement on the face, markers settled, non-rigid registration, robust transfer
  paper,   // the paper exactly: placement in front, shrinking with collision freeze, rays + Shepard
};
enum class TransferKind {
  rays,      // Maskle weight transfer (paper 3.3)
  envelope,  // envelope baseline with the same re-created bones
};

// The defaults are the default method's (Method::maskle); fit_options_for(Method::paper) is the
// paper's preset over them.
struct FitOptions {
  Method method = Method::maskle;
  TransferKind transfer = TransferKind::rays;
  PlacementOptions placement;
  MarkerHintOptions hint;
  ShrinkOptions shrink;
  RegisterOptions registration;
  TransferOptions transfer_options;
  SmoothOptions smooth;
  EnvelopeOptions envelope;
  // Fill FitResult::dense_weights (#V x #J floats). Callers that only write the rig turn it off:
  // at millions of vertices it is the largest array of the run (docs/performance.md).
  bool keep_dense_weights = true;
};

// The options of a method: the defaults for Method::maskle; for Method::paper the stage settings
// the paper decides (placement in front, shrinking, Shepard interpolation, rays without bounds or
// the robust additions, two smoothing iterations) over them. Callers start from these and
// override single settings.
FitOptions fit_options_for(Method method);

// `options` with the settings `maskle` carries (Maskle::fit) applied: the step between the
// method's defaults and the caller's own overrides. Only the default method with the Maskle's
// weight transfer (Method::maskle, TransferKind::rays) takes them; the paper method and the
// envelope baseline keep their own.
FitOptions with_maskle_settings(FitOptions options, const Maskle& maskle);
// The caller's own smoothing (--smooth N, smooth=N): N iterations, replacing a carried radius.
void set_smoothing_iterations(FitOptions& options, int iterations);

// One pipeline stage as reported by -v and --report.
struct StageReport {
  std::string name;
  double seconds = 0.0;
  std::vector<std::pair<std::string, double>> counts;  // name -> value, in order
};

// Progress callback: stage name and fraction done (0..1). May be empty.
using Progress = std::function<void(const std::string& stage, double fraction)>;

// Times one stage and reports it: reports progress 0 when made and 1 when it ends, and appends
// its StageReport (the time from construction, the counts in the order given) to `out` then.
class StageTimer {
 public:
  StageTimer(std::vector<StageReport>& out, const Progress& progress, const std::string& name);
  ~StageTimer();
  StageTimer(const StageTimer&) = delete;
  StageTimer& operator=(const StageTimer&) = delete;
  void count(const std::string& name, double value);

 private:
  std::vector<StageReport>& out_;
  const Progress& progress_;
  StageReport report_;
  std::chrono::steady_clock::time_point start_;
};

struct FitResult {
  FaceRig rig;                         // joints + finished skin weights, ready to write
  std::vector<float> dense_weights;    // #V x #J (face vertices, unwelded order); empty when
                                       // FitOptions::keep_dense_weights is off
  std::vector<glm::vec3> fitted_mask;  // the mask's fitted vertices, world space
  Placement placement;
  std::vector<StageReport> stages;
  std::vector<std::string> warnings;  // e.g. "shrinking stopped at the iteration bound"
};

// Runs the pipeline on the face mesh `face` (world-space positions and triangles; its normals are
// not used, the welded mesh's are computed) with markers (indices into face.positions);
// `face_file` names the face in errors. Throws Error(input) for degenerate or swapped markers,
// Error(fit) when the markers do not describe a face (options.placement.face_check) or the Maskle
// cannot be fitted (degenerate placement, nothing weighted).
FitResult fit_face(const TriMesh& face, const std::string& face_file, const MarkerIndices& markers,
                   const Maskle& maskle, const FitOptions& options, const Progress& progress = {});

}  // namespace maskle

namespace maskle {

// Limits the worker threads of the parallel stages while the returned handle lives (0 = all
// cores). Results are byte-identical whatever the count.
std::shared_ptr<void> limit_threads(int threads);

// The cores this process may run on: the CPUs of its affinity mask (what `taskset` or a Slurm
// allocation leaves it), not every core of the machine.
int available_cores();

}  // namespace maskle
