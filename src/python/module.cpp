// The Python module `maskle` (docs/python.md): the library's fit, marker search and comparison for
// scripts, with numpy arrays. The one file that sees pybind11; the JSON documents are the CLI's
// (src/cli/report.h), so a report or a score from Python equals the command line's.
#include <dlfcn.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "../cli/report.h"
#include "maskle/error.h"
#include "maskle/file_util.h"
#include "maskle/find_markers.h"
#include "maskle/fit.h"
#include "maskle/gltf_io.h"
#include "maskle/markers.h"
#include "maskle/rig.h"

namespace py = pybind11;
using json = nlohmann::ordered_json;

namespace maskle::python {

namespace {

// The exception classes (InputError: ValueError, FitError: RuntimeError, OutputError: OSError); the
// exit code of a maskle::Error picks one, its message is the CLI's one line.
PyObject* input_error_type = nullptr;
PyObject* fit_error_type = nullptr;
PyObject* output_error_type = nullptr;

PyObject* error_type(ExitCode code) {
  switch (code) {
    case ExitCode::usage:
    case ExitCode::input:
      return input_error_type;
    case ExitCode::output:
      return output_error_type;
    default:
      return fit_error_type;
  }
}

// StageTimer keeps a reference to its Progress: one that outlives every stage.
const Progress no_progress;

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// The folder of this extension file: the bundled Maskles may be installed beside it.
std::string module_dir() {
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(&module_dir), &info) == 0 || !info.dli_fname) return ".";
  const std::string so = info.dli_fname;
  return so.find('/') == std::string::npos ? "." : so.substr(0, so.find_last_of('/'));
}

// The bundled default Maskle, looked for as the CLI does but from the module: $MASKLE_MASKLES, a
// maskles/ folder beside the extension, the installed share/maskle/maskles, the source tree.
std::string default_maskle_path(const std::string& file = "default.glb") {
  std::vector<std::string> candidates;
  if (const char* env = std::getenv("MASKLE_MASKLES")) candidates.push_back(std::string(env) + "/" + file);
  candidates.push_back(module_dir() + "/maskles/" + file);
  candidates.push_back(std::string(MASKLE_INSTALLED_MASKLES) + "/" + file);
  candidates.push_back(std::string(MASKLE_SOURCE_MASKLES) + "/" + file);
  for (const std::string& c : candidates)
    if (access(c.c_str(), R_OK) == 0) return c;
  throw input_error(file, "",
                    "the bundled Maskle was not found (looked in $MASKLE_MASKLES, beside the module, " +
                        std::string(MASKLE_INSTALLED_MASKLES) + "); pass maskle=PATH");
}

// A path argument: str or os.PathLike. `what` names the argument in the error.
std::string path_arg(const py::handle& value, const char* what) {
  if (py::isinstance<py::str>(value)) return value.cast<std::string>();
  if (py::hasattr(value, "__fspath__")) {
    py::object p = py::module_::import("os").attr("fspath")(value);
    if (py::isinstance<py::str>(p)) return p.cast<std::string>();
    if (py::isinstance<py::bytes>(p)) return p.cast<std::string>();
  }
  throw Error(
      ExitCode::input, "", what,
      "expected a path (str or os.PathLike), got " + std::string(py::str(py::type::of(value).attr("__name__"))));
}

std::string maskle_arg(const py::object& value) {
  return value.is_none() ? default_maskle_path() : path_arg(value, "maskle");
}

// No maskle given: the other bundled Maskles the marker search tries as template, found beside the
// module as the default Maskle is (cli::marker_templates; find_markers_among).
std::vector<MarkerTemplate> marker_templates(const py::object& maskle_value) {
  if (!maskle_value.is_none()) return {};
  return cli::marker_templates([](const std::string& file) { return default_maskle_path(file); });
}

// The markers argument before the face is loaded: a file, a dict of the ten names (or a markers
// document {"markers": {...}}), or None for the automatic search.
struct MarkersArg {
  enum Kind { search, file, dict } kind = search;
  std::string path;  // kind == file
  json object;       // kind == dict: {"markers": {...}} as the markers format has it
};

json marker_value(const py::handle& v, const std::string& name) {
  if (py::isinstance<py::bool_>(v)) return v.cast<bool>();
  if (PyIndex_Check(v.ptr())) {
    py::int_ i = py::reinterpret_steal<py::int_>(PyNumber_Index(v.ptr()));
    if (!i) throw py::error_already_set();
    int overflow = 0;
    const long long n = PyLong_AsLongLongAndOverflow(i.ptr(), &overflow);
    if (overflow != 0) throw Error(ExitCode::input, "markers", name, "the vertex index is out of range");
    return n;
  }
  if (PyFloat_Check(v.ptr())) return v.cast<double>();
  if (py::isinstance<py::str>(v)) return v.cast<std::string>();
  if (v.is_none()) return nullptr;
  throw Error(ExitCode::input, "markers", name,
              "expected a vertex index, got " + std::string(py::str(py::type::of(v).attr("__name__"))));
}

MarkersArg markers_arg(const py::object& value) {
  MarkersArg m;
  if (value.is_none()) return m;
  if (!py::isinstance<py::dict>(value)) {
    m.kind = MarkersArg::file;
    m.path = path_arg(value, "markers");
    return m;
  }
  py::dict d = value.cast<py::dict>();
  if (d.size() == 1 && d.contains("markers") && py::isinstance<py::dict>(d["markers"]))
    d = d["markers"].cast<py::dict>();
  json names = json::object();
  for (const auto& kv : d) {
    if (!py::isinstance<py::str>(kv.first))
      throw Error(ExitCode::input, "markers", "", "the names must be strings, got " + std::string(py::repr(kv.first)));
    const std::string name = kv.first.cast<std::string>();
    names[name] = marker_value(kv.second, name);
  }
  m.kind = MarkersArg::dict;
  m.object = {{"markers", names}};
  return m;
}

MarkerIndices resolve_markers(const MarkersArg& m, uint32_t vertex_count) {
  if (m.kind == MarkersArg::file) return load_markers(m.path, vertex_count);
  return parse_markers(m.object.dump(), vertex_count, "markers");
}

// The report's "markers": the file as given, or the dict's ten names (null for the search).
json header_markers(const MarkersArg& m) {
  if (m.kind == MarkersArg::file) return m.path;
  if (m.kind == MarkersArg::dict) return m.object.at("markers");
  return nullptr;
}

json markers_dict(const MarkerIndices& markers) {
  json j = json::object();
  for (int k = 0; k < marker_count; ++k) j[marker_names()[size_t(k)]] = markers[size_t(k)];
  return j;
}

py::object to_python(const json& j) { return py::module_::import("json").attr("loads")(j.dump()); }

FitOptions options_for(const std::string& method, const std::string& transfer, std::optional<int> smooth, bool force) {
  if (method != "maskle" && method != "paper")
    throw Error(ExitCode::usage, "", "method", "'" + method + "' is not one of maskle, paper");
  if (transfer != "rays" && transfer != "envelope")
    throw Error(ExitCode::usage, "", "transfer", "'" + transfer + "' is not one of rays, envelope");
  if (smooth && (*smooth < 0 || *smooth > 1000))
    throw Error(ExitCode::usage, "", "smooth", std::to_string(*smooth) + " is not in [0, 1000]");
  FitOptions options = fit_options_for(method == "paper" ? Method::paper : Method::maskle);
  options.keep_dense_weights = false;  // the weights are read from the finished skin, as written
  options.transfer = transfer == "envelope" ? TransferKind::envelope : TransferKind::rays;
  options.placement.face_check.enabled = !force;  // smooth is applied after the Maskle's settings
  return options;
}

void check_threads(int threads) {
  if (threads < 0 || threads > 4096)
    throw Error(ExitCode::usage, "", "threads", std::to_string(threads) + " is not in [0, 4096]");
}

// A finished fit: what `maskle fit` holds before it writes, and the report it would write.
struct Rig {
  std::shared_ptr<FaceScene> face;  // null for fit_arrays: no glTF document to write into
  TriMesh mesh;                     // the face's geometry (fit_arrays; face->mesh otherwise)
  FitResult result;
  MarkerIndices markers{};
  std::optional<MarkerSearch> search;
  cli::FitReportHeader header;
  json settings;
  std::vector<StageReport> stages;
  std::vector<std::string> warnings;  // the report's: the fit's, then the writer's
  std::vector<std::string> all_warnings;
  double seconds = 0.0;
  std::shared_ptr<std::vector<float>> weights;  // #V x #J, from the four influences per vertex
  // After save(): the output and its write stage.
  std::optional<std::string> output;
  std::optional<StageReport> write_stage;
  std::vector<std::string> write_warnings;

  const TriMesh& face_mesh() const { return face ? face->mesh : mesh; }
};

// The common tail of fit and fit_arrays (the GIL released): the marker search when there are no
// markers, the pipeline, the dense weights of the skin as written.
void finish_fit(Rig& rig, const std::string& file, const Maskle& maskle, bool search, const FitOptions& options,
                const std::vector<MarkerTemplate>& others) {
  const Progress& progress = no_progress;
  const TriMesh& mesh = rig.face_mesh();
  std::string choice_warning;
  if (search) {
    rig.search = cli::search_markers(mesh, file, maskle, rig.stages, progress, others);
    rig.markers = rig.search->markers;
    rig.all_warnings.insert(rig.all_warnings.end(), rig.search->warnings.begin(), rig.search->warnings.end());
    rig.header.search = &*rig.search;
    const std::string maskle_path = rig.header.maskle.is_string() ? rig.header.maskle.get<std::string>() : "";
    rig.header.search_template = cli::search_template(*rig.search, maskle_path, others);
    choice_warning = cli::template_warning(*rig.search, rig.header.search_template, maskle_path);
  }
  rig.result = fit_face(mesh, file, rig.markers, maskle, options, progress);
  if (!choice_warning.empty()) rig.result.warnings.insert(rig.result.warnings.begin(), choice_warning);
  rig.stages.insert(rig.stages.end(), rig.result.stages.begin(), rig.result.stages.end());
  rig.warnings = rig.result.warnings;
  rig.all_warnings.insert(rig.all_warnings.end(), rig.warnings.begin(), rig.warnings.end());
  rig.weights = std::make_shared<std::vector<float>>(dense_weights(rig.result.rig, mesh.positions.size()));
}

std::shared_ptr<Rig> fit(const py::object& face_arg, const py::object& markers_arg_in, const py::object& maskle_arg_in,
                         const std::string& method, int threads, const std::string& transfer, std::optional<int> smooth,
                         const std::optional<std::string>& mesh_name, const std::optional<std::string>& node_name,
                         bool force, std::optional<bool> one_to_one) {
  const std::string input = path_arg(face_arg, "face");
  const MarkersArg markers_in = markers_arg(markers_arg_in);
  const std::string maskle_path = maskle_arg(maskle_arg_in);
  const std::vector<MarkerTemplate> others = marker_templates(maskle_arg_in);  // no maskle: the choice
  FitOptions options = options_for(method, transfer, smooth, force);
  check_threads(threads);
  if (mesh_name && node_name) throw Error(ExitCode::usage, "", "node", "give mesh or node, not both");
  auto rig = std::make_shared<Rig>();
  {
    py::gil_scoped_release release;
    const auto limit = limit_threads(threads);
    const auto t0 = std::chrono::steady_clock::now();
    rig->face = std::make_shared<FaceScene>();
    FaceScene& face = *rig->face;
    Maskle maskle;
    {
      StageTimer st(rig->stages, no_progress, "load");
      FaceLoadOptions lo;
      lo.mesh_name = mesh_name.value_or("");
      lo.node_name = node_name.value_or("");
      face = load_face(input, lo);
      if (markers_in.kind != MarkersArg::search)
        rig->markers = resolve_markers(markers_in, uint32_t(face.mesh.positions.size()));
      maskle = load_maskle(maskle_path);
      replace_existing_joints(face, maskle.joint_names);
      check_rig_write_options(face, maskle.joint_names, RigWriteOptions{});
      cli::count_loaded(st, face, maskle);
    }
    rig->all_warnings = face.warnings;
    rig->header.input = input;
    rig->header.markers = header_markers(markers_in);
    rig->header.maskle = maskle_path;
    rig->header.output = nullptr;
    options = with_maskle_settings(options, maskle);
    if (smooth) set_smoothing_iterations(options, *smooth);  // an argument given overrides the Maskle's
    if (one_to_one) options.registration.one_to_one = *one_to_one;
    rig->settings = cli::settings_json(method, transfer, threads, options);
    finish_fit(*rig, face.path, maskle, markers_in.kind == MarkersArg::search, options, others);
    rig->seconds = seconds_since(t0);
  }
  return rig;
}

// Positions (V, 3) of any float dtype and triangles (F, 3) of any integer dtype, checked as the
// glTF reader checks a file: finite positions, indices inside the vertices.
TriMesh mesh_from_arrays(const py::object& positions_in, const py::object& triangles_in) {
  const char* file = "arrays";
  py::module_ np = py::module_::import("numpy");
  py::array positions = np.attr("asarray")(positions_in);
  py::array triangles = np.attr("asarray")(triangles_in);
  const auto kind = [](const py::array& a) { return a.dtype().kind(); };
  const auto shape = [](const py::array& a) { return std::string(py::str(a.attr("shape"))); };
  const auto dtype = [](const py::array& a) { return std::string(py::str(a.dtype())); };
  if (positions.ndim() != 2 || positions.shape(1) != 3)
    throw Error(ExitCode::input, file, "positions", "shape " + shape(positions) + ": expected (V, 3)");
  if (kind(positions) != 'f')
    throw Error(ExitCode::input, file, "positions", "dtype " + dtype(positions) + ": expected a float dtype");
  if (triangles.ndim() != 2 || triangles.shape(1) != 3)
    throw Error(ExitCode::input, file, "triangles", "shape " + shape(triangles) + ": expected (F, 3)");
  if (kind(triangles) != 'i' && kind(triangles) != 'u')
    throw Error(ExitCode::input, file, "triangles", "dtype " + dtype(triangles) + ": expected an integer dtype");
  const size_t vertices = size_t(positions.shape(0)), faces = size_t(triangles.shape(0));
  if (vertices < 3) throw Error(ExitCode::input, file, "positions", "fewer than 3 vertices");
  if (faces < 1) throw Error(ExitCode::input, file, "triangles", "no triangles");
  if (vertices > size_t(UINT32_MAX)) throw Error(ExitCode::input, file, "positions", "too many vertices");
  TriMesh mesh;
  auto p = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(positions);
  auto t = py::array_t<int64_t, py::array::c_style | py::array::forcecast>::ensure(triangles);
  if (!p || !t) throw py::error_already_set();
  if (kind(triangles) == 'u' && triangles.itemsize() == 8) {
    // uint64 above INT64_MAX would wrap: compare against the vertex count in the unsigned type.
    py::object too_big = np.attr("any")(np.attr("greater_equal")(triangles, py::int_(vertices)));
    if (too_big.cast<bool>()) throw Error(ExitCode::input, file, "triangles", "an index is not below the vertex count");
  }
  mesh.positions.resize(vertices);
  const float* pd = p.data();
  for (size_t v = 0; v < vertices; ++v) {
    const glm::vec3 q(pd[3 * v], pd[3 * v + 1], pd[3 * v + 2]);
    if (!std::isfinite(q.x) || !std::isfinite(q.y) || !std::isfinite(q.z))
      throw Error(ExitCode::input, file, "positions", "non-finite position at vertex " + std::to_string(v));
    mesh.positions[v] = q;
  }
  mesh.triangles.resize(faces);
  const int64_t* td = t.data();
  for (size_t f = 0; f < faces; ++f) {
    for (int c = 0; c < 3; ++c) {
      const int64_t i = td[3 * f + size_t(c)];
      if (i < 0 || uint64_t(i) >= vertices)
        throw Error(ExitCode::input, file, "triangles",
                    "triangle " + std::to_string(f) + " has index " + std::to_string(i) + ", not in [0, " +
                        std::to_string(vertices) + ")");
      mesh.triangles[f][c] = uint32_t(i);
    }
  }
  mesh.normals = vertex_normals(mesh.positions, mesh.triangles);
  return mesh;
}

std::shared_ptr<Rig> fit_arrays(const py::object& positions, const py::object& triangles,
                                const py::object& markers_arg_in, const py::object& maskle_arg_in,
                                const std::string& method, int threads, const std::string& transfer,
                                std::optional<int> smooth, bool force, std::optional<bool> one_to_one) {
  const MarkersArg markers_in = markers_arg(markers_arg_in);
  const std::string maskle_path = maskle_arg(maskle_arg_in);
  const std::vector<MarkerTemplate> others = marker_templates(maskle_arg_in);  // no maskle: the choice
  FitOptions options = options_for(method, transfer, smooth, force);
  check_threads(threads);
  auto rig = std::make_shared<Rig>();
  rig->mesh = mesh_from_arrays(positions, triangles);
  {
    py::gil_scoped_release release;
    const auto limit = limit_threads(threads);
    const auto t0 = std::chrono::steady_clock::now();
    Maskle maskle;
    {
      StageTimer st(rig->stages, no_progress, "load");
      if (markers_in.kind != MarkersArg::search)
        rig->markers = resolve_markers(markers_in, uint32_t(rig->mesh.positions.size()));
      maskle = load_maskle(maskle_path);
      st.count("vertices", double(rig->mesh.positions.size()));
      st.count("triangles", double(rig->mesh.triangles.size()));
      st.count("normals_from_file", 0.0);
      st.count("maskle_vertices", double(maskle.vertex_count()));
      st.count("maskle_triangles", double(maskle.triangles.size()));
      st.count("joints", double(maskle.joint_count()));
    }
    rig->header.input = nullptr;
    rig->header.markers = header_markers(markers_in);
    rig->header.maskle = maskle_path;
    rig->header.output = nullptr;
    options = with_maskle_settings(options, maskle);
    if (smooth) set_smoothing_iterations(options, *smooth);  // an argument given overrides the Maskle's
    if (one_to_one) options.registration.one_to_one = *one_to_one;
    rig->settings = cli::settings_json(method, transfer, threads, options);
    finish_fit(*rig, "arrays", maskle, markers_in.kind == MarkersArg::search, options, others);
    rig->seconds = seconds_since(t0);
  }
  return rig;
}

void save(Rig& rig, const py::object& path_in) {
  const std::string path = path_arg(path_in, "path");
  if (!rig.face)
    throw Error(ExitCode::output, path, "",
                "a rig from fit_arrays has no glTF document to write into; fit the file with maskle.fit to save");
  py::gil_scoped_release release;
  const FaceScene& face = *rig.face;
  // The face's file and its external buffers and images; a .gltf output's .bin too.
  refuse_output_over_inputs(path, true, face.files, "output");
  std::vector<StageReport> stages;
  RigWriteReport written;
  {
    StageTimer st(stages, no_progress, "write");
    written = write_rigged_face(face, rig.result.rig, path, RigWriteOptions{});
    st.count("vertices", double(face.mesh.positions.size()));
    st.count("joints", double(rig.result.rig.joint_names.size()));
    st.count("existing_skin_joints", double(face.skin_joint_names.size()));
    st.count("dropped_influences", double(written.dropped_influences));
  }
  rig.output = path;
  rig.write_stage = stages.front();
  rig.write_warnings = written.warnings;
}

py::object report(const Rig& rig) {
  cli::FitReportHeader header = rig.header;
  if (rig.output) header.output = *rig.output;
  std::vector<StageReport> stages = rig.stages;
  std::vector<std::string> warnings = rig.warnings;
  double total = rig.seconds;
  if (rig.write_stage) {
    stages.push_back(*rig.write_stage);
    total += rig.write_stage->seconds;
    warnings.insert(warnings.end(), rig.write_warnings.begin(), rig.write_warnings.end());
  }
  return to_python(cli::fit_report_json(header, rig.settings, rig.result, stages, warnings, total));
}

py::array weights_array(const Rig& rig) {
  const size_t joints = rig.result.rig.joint_names.size();
  const size_t vertices = joints ? rig.weights->size() / joints : 0;
  // The array views the rig's weights; the capsule keeps them alive as long as the array.
  auto* keep = new std::shared_ptr<std::vector<float>>(rig.weights);
  py::capsule owner(keep, [](void* p) { delete static_cast<std::shared_ptr<std::vector<float>>*>(p); });
  py::array_t<float> a({vertices, joints}, {joints * sizeof(float), sizeof(float)}, rig.weights->data(), owner);
  py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return a;
}

// Points as a (N, 3) float64 array (a copy).
py::array points_array(const std::vector<glm::vec3>& q) {
  py::array_t<double> a({q.size(), size_t(3)});
  auto m = a.mutable_unchecked<2>();
  for (size_t i = 0; i < q.size(); ++i)
    for (int c = 0; c < 3; ++c) m(ssize_t(i), c) = double(q[i][c]);
  return a;
}

// The marker search of `maskle markers`; `template_path`, when given, receives the template used.
MarkerSearch search_face(const py::object& face_arg, const py::object& maskle_arg_in, int threads,
                         const std::optional<std::string>& mesh_name, const std::optional<std::string>& node_name,
                         std::string* template_path = nullptr) {
  const std::string input = path_arg(face_arg, "face");
  const std::string maskle_path = maskle_arg(maskle_arg_in);
  const std::vector<MarkerTemplate> others = marker_templates(maskle_arg_in);  // no maskle: the choice
  check_threads(threads);
  if (mesh_name && node_name) throw Error(ExitCode::usage, "", "node", "give mesh or node, not both");
  py::gil_scoped_release release;
  const auto limit = limit_threads(threads);
  FaceLoadOptions lo;
  lo.mesh_name = mesh_name.value_or("");
  lo.node_name = node_name.value_or("");
  const FaceScene face = load_face(input, lo);
  const Maskle maskle = load_maskle(maskle_path);
  std::vector<StageReport> stages;
  MarkerSearch s = cli::search_markers(face.mesh, face.path, maskle, stages, no_progress, others);
  if (template_path) *template_path = cli::search_template(s, maskle_path, others);
  return s;
}

}  // namespace

}  // namespace maskle::python

PYBIND11_MODULE(maskle, m) {
  using namespace maskle;
  using namespace maskle::python;
  m.doc() =
      "maskle: automatic facial rigging with the Maskle (Evans et al. 2009).\n\n"
      "fit() rigs a face file, fit_arrays() a mesh given as numpy arrays; the Rig they return has the\n"
      "joints, the skin weights, the report of `maskle fit --report`, and save() writes the same file\n"
      "as `maskle fit`. find_markers() and marker_search() run the automatic marker search, compare()\n"
      "scores a rig against a gold standard as `maskle compare --json`. Errors: InputError (bad input,\n"
      "a ValueError), FitError (the fit failed), OutputError (cannot write, an OSError); their message\n"
      "is the command line's one-line error. The GIL is released while maskle works. See docs/python.md.";
  m.attr("__version__") = MASKLE_VERSION;

  input_error_type = PyErr_NewExceptionWithDoc(
      "maskle.InputError", "An input is missing, unreadable or invalid (the CLI's exit code 1 or 2).", PyExc_ValueError,
      nullptr);
  fit_error_type = PyErr_NewExceptionWithDoc(
      "maskle.FitError", "The Maskle could not be fitted to the face, or no face was found (exit code 3).",
      PyExc_RuntimeError, nullptr);
  output_error_type = PyErr_NewExceptionWithDoc("maskle.OutputError", "An output could not be written (exit code 4).",
                                                PyExc_OSError, nullptr);
  m.attr("InputError") = py::handle(input_error_type);
  m.attr("FitError") = py::handle(fit_error_type);
  m.attr("OutputError") = py::handle(output_error_type);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const Error& e) {
      PyErr_SetString(error_type(e.code()), e.message().c_str());
    }
  });

  py::class_<Rig, std::shared_ptr<Rig>>(m, "Rig",
                                        "A fitted face: the Maskle's joints and the skin weights, ready to save.")
      .def_property_readonly(
          "joint_names", [](const Rig& r) { return r.result.rig.joint_names; },
          "The joints in the skin's order (joint 0 the root), list of str.")
      .def_property_readonly(
          "joint_parents", [](const Rig& r) { return r.result.rig.joint_parents; },
          "Each joint's parent index into joint_names, -1 for the root; list of int.")
      .def_property_readonly(
          "joint_positions", [](const Rig& r) { return points_array(r.result.rig.joint_positions); },
          "The joints' positions, world space: numpy array (J, 3) float64.")
      .def_property_readonly(
          "fitted_maskle", [](const Rig& r) { return points_array(r.result.fitted_mask); },
          "The fitted Maskle's vertices, world space: numpy array (M, 3) float64 in the Maskle's "
          "own vertex order (what the weights were transferred from; the preview draws it).")
      .def_property_readonly("weights", &weights_array,
                             "The skin weights: numpy array (V, J) float32 (read-only, no copy), rows in the face's "
                             "own vertex order, columns in joint_names order; each row holds the vertex's four "
                             "influences as written to the file and sums to 1.")
      .def_property_readonly(
          "markers", [](const Rig& r) { return to_python(markers_dict(r.markers)); },
          "The ten markers the fit used (given or found): dict name -> vertex index.")
      .def_property_readonly(
          "warnings", [](const Rig& r) { return r.all_warnings; },
          "Warnings of the load, marker search and fit (the CLI prints them on stderr); list of str.")
      .def_property_readonly("report", &report,
                             "The report of `maskle fit --report` as a dict (settings, placement, stages, joints, "
                             "warnings, ...). 'output' is None and there is no 'write' stage until save().")
      .def("save", &save, py::arg("path"),
           "save(path)\n\nWrites the rigged face as `maskle fit -o path` does with the same settings: the same "
           "bytes (.glb, or .gltf with a .bin beside it). Raises OutputError when it cannot write, InputError "
           "when path is the input.")
      .def("__repr__", [](const Rig& r) {
        return "<maskle.Rig: " + std::to_string(r.face_mesh().positions.size()) + " vertices, " +
               std::to_string(r.result.rig.joint_names.size()) + " joints>";
      });

  m.def(
      "fit", &fit, py::arg("face"), py::arg("markers") = py::none(), py::arg("maskle") = py::none(),
      py::arg("method") = "maskle", py::arg("threads") = 0, py::kw_only(), py::arg("transfer") = "rays",
      py::arg("smooth") = py::none(), py::arg("mesh") = py::none(), py::arg("node") = py::none(),
      py::arg("force") = false, py::arg("one_to_one") = py::none(),
      R"doc(fit(face, markers=None, maskle=None, method="maskle", threads=0, *, transfer="rays", smooth=None, mesh=None, node=None, force=False, one_to_one=None) -> Rig

Rigs the face in a .glb/.gltf file, as `maskle fit -i face` does.

face     path of the face (str or os.PathLike).
markers  the ten marker vertices: a markers JSON file, a dict of the ten names -> vertex index
         (or {"markers": {...}}), or None to find them automatically (as `maskle fit` without -m;
         the search is in Rig.report["marker_search"]).
maskle   the Maskle file; None: the bundled default Maskle.
method   "maskle" (default) or "paper" (the paper exactly), as --method.
threads  worker threads, 0 = all cores (results do not depend on it). The limit is process-wide
         while the fit runs (TBB), so concurrent fits should pass the same value.
transfer "rays" or "envelope", as --transfer; smooth: smoothing iterations, as --smooth (replaces
         the Maskle's carried iterations or radius); one_to_one: True or False, as
         --reg-one-to-one on|off (None: the default, or the Maskle's carried setting).
mesh, node  the face mesh or node by name, as --mesh/--node (default: the largest triangle mesh).
force    rig even when the markers do not describe a face, as --force.

Raises InputError (bad file, markers, arguments), FitError (the fit failed, no face found, or
markers that do not describe a face).
The GIL is released while fitting: fits in a thread pool run in parallel.)doc");

  m.def(
      "fit_arrays", &fit_arrays, py::arg("positions"), py::arg("triangles"), py::arg("markers") = py::none(),
      py::arg("maskle") = py::none(), py::arg("method") = "maskle", py::arg("threads") = 0, py::kw_only(),
      py::arg("transfer") = "rays", py::arg("smooth") = py::none(), py::arg("force") = false,
      py::arg("one_to_one") = py::none(),
      R"doc(fit_arrays(positions, triangles, markers=None, maskle=None, method="maskle", threads=0, *, transfer="rays", smooth=None, force=False, one_to_one=None) -> Rig

Rigs a face given as arrays: positions (V, 3) of a float dtype, world space; triangles (F, 3) of an
integer dtype, counter-clockwise = front. The same fit as fit() on a file with these vertices
(markers, maskle, method, threads, transfer, smooth, force, one_to_one as in fit()). The Rig has no glTF document:
save() raises OutputError; read joint_positions and weights instead.

Raises InputError for wrong shapes or dtypes, non-finite positions, indices out of range, bad markers.)doc");

  m.def(
      "find_markers",
      [](const py::object& face, const py::object& maskle, int threads, const std::optional<std::string>& mesh,
         const std::optional<std::string>& node) {
    return to_python(markers_dict(search_face(face, maskle, threads, mesh, node).markers));
      },
      py::arg("face"), py::arg("maskle") = py::none(), py::arg("threads") = 0, py::kw_only(),
      py::arg("mesh") = py::none(), py::arg("node") = py::none(),
      R"doc(find_markers(face, maskle=None, threads=0, *, mesh=None, node=None) -> dict

The ten markers found automatically on the face file, as `maskle markers` writes them: dict
name -> vertex index (pass it to fit(markers=...)). marker_search() gives the confidences too.
Raises FitError when no face is found (a marker's confidence below the threshold), InputError
for a bad file.)doc");

  m.def(
      "marker_search",
      [](const py::object& face, const py::object& maskle, int threads, const std::optional<std::string>& mesh,
         const std::optional<std::string>& node) {
    std::string used;
    const MarkerSearch s = search_face(face, maskle, threads, mesh, node, &used);
    return to_python(cli::marker_search_json(s, used));
      },
      py::arg("face"), py::arg("maskle") = py::none(), py::arg("threads") = 0, py::kw_only(),
      py::arg("mesh") = py::none(), py::arg("node") = py::none(),
      R"doc(marker_search(face, maskle=None, threads=0, *, mesh=None, node=None) -> dict

The automatic marker search in full, the "marker_search" block of `maskle markers --report`:
{"markers": {name: {"vertex", "position", "confidence"}}, "residual_face_units",
"unmatched_fraction", "face_size", "axes", "hypotheses", "template", "coincidence", "shares", "warnings"}
(template: the Maskle searched with; coincidence: the fraction of its mask's edges on face edges;
shares: "mesh", "surface" or "none", how the face matched the chosen template).
Raises as find_markers().)doc");

  m.def(
      "compare",
      [](const py::object& gold_in, const py::object& result_in, const py::object& gold_weights_in) {
    const std::string gold = path_arg(gold_in, "gold"), result = path_arg(result_in, "result");
    const std::string gold_weights = gold_weights_in.is_none() ? "" : path_arg(gold_weights_in, "gold_weights");
    json doc;
    {
      py::gil_scoped_release release;
      doc = cli::compare_json(cli::compare_files(gold, result, gold_weights), gold, result);
    }
    return to_python(doc);
      },
      py::arg("gold"), py::arg("result"), py::arg("gold_weights") = py::none(),
      R"doc(compare(gold, result, gold_weights=None) -> dict

Scores a rigged result against a gold-standard rig: the dict `maskle compare --json` prints
(case_mean, per_bone, rest, max_abs_diff, worst_vertex, dominant_agreement, scored_vertices,
n_vertices, missing_joints, deformation, gold, result, gold_weights); deformation: the vertex
distances in the four standard poses, {"mean_mm", "p95_mm", "max_mm", "mean_pct", "p95_pct",
"max_pct", "face_size_mm", "poses": {pose: the same six}}. gold_weights: the untruncated gold weights
(default: gold_weights.f32 beside the gold file when present). Facial joints missing in the result
are listed in missing_joints (the CLI then exits 2). Raises InputError for bad files or when the
two files do not have the same vertices.)doc");
}
