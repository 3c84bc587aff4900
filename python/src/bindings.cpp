// SPDX-License-Identifier: Apache-2.0
// nanobind bindings of the kdskip library: the thin, typed layer under the
// Pythonic API of python/kdskip/__init__.py (which checks and converts the
// arguments, so this file stays close to the C++ API).
//
// What matters here:
//  - zero copy: a C-contiguous numpy array is viewed by a kdskip::Volume, the
//    Builder holding a reference to the array so its memory stays alive;
//  - the GIL is released for prepare() and build() (a mutex serializes builds
//    of one Builder, since builders are not reentrant);
//  - kdskip::Error becomes the Python exception of its code (exception_type),
//    with the code's name as the exception's `code` attribute.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/array.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/string_view.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <iomanip>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>

#include "kdskip/builder.hpp"
#include "kdskip/error.hpp"
#include "kdskip/io.hpp"
#include "kdskip/labels.hpp"
#include "kdskip/transfer_function.hpp"
#include "kdskip/tree.hpp"
#include "kdskip/version.hpp"
#include "kdskip/volume.hpp"
#include "kdskip/front.hpp"
#include "tools/report.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace {

using kdskip::ScalarType;

// Any dtype, 3-D, C order, on the CPU, read-only is fine (np.fromfile of a
// read-only memmap, np.broadcast_to, ...): we never write to it.
using VolumeArray = nb::ndarray<nb::ro, nb::ndim<3>, nb::c_contig, nb::device::cpu>;

// kdskip.UnsupportedError: both a ValueError (the input is not usable, as
// before codes existed) and a NotImplementedError (what it is: a feature the
// library lacks). Created once in NB_MODULE.
PyObject* unsupported_error = nullptr;

// The Python exception type of each kdskip::ErrorCode; the message is the
// library's, and the exception's `code` attribute the code's name.
PyObject* exception_type(kdskip::ErrorCode code) {
    switch (code) {
        case kdskip::ErrorCode::NotFound: return PyExc_FileNotFoundError;
        case kdskip::ErrorCode::Argument:
        case kdskip::ErrorCode::Format: return PyExc_ValueError;
        case kdskip::ErrorCode::Unsupported: return unsupported_error;
        case kdskip::ErrorCode::OutOfMemory: return PyExc_MemoryError;
        case kdskip::ErrorCode::Io: return PyExc_OSError;
        case kdskip::ErrorCode::Internal: return PyExc_RuntimeError;
    }
    return PyExc_RuntimeError;
}

// Text that may quote file names that are not UTF-8, as a Python str with
// those bytes escaped (\xff) rather than a UnicodeDecodeError.
nb::str escaped_text(std::string_view text) {
    PyObject* s = PyUnicode_DecodeUTF8(text.data(), Py_ssize_t(text.size()), "backslashreplace");
    if (!s) throw nb::python_error();
    return nb::steal<nb::str>(s);
}

void translate_error(const std::exception_ptr& p, void*) {
    try {
        std::rethrow_exception(p);
    } catch (const kdskip::Error& e) {
        PyObject* type = exception_type(e.code());
        // Messages may quote file names that are not UTF-8: escape those
        // bytes (\xff) rather than fail to make the exception at all.
        const std::string_view what = e.what();
        PyObject* message = PyUnicode_DecodeUTF8(what.data(), Py_ssize_t(what.size()), "backslashreplace");
        if (!message) return;
        PyObject* value = PyObject_CallFunctionObjArgs(type, message, nullptr);
        Py_DECREF(message);
        if (!value) return;  // the constructor's own error is set
        const std::string_view name = kdskip::error_code_name(e.code());
        PyObject* code = PyUnicode_FromStringAndSize(name.data(), Py_ssize_t(name.size()));
        if (code) PyObject_SetAttrString(value, "code", code);
        Py_XDECREF(code);
        PyErr_SetObject(type, value);
        Py_DECREF(value);
    }
}

// A file path from Python: a str, bytes or os.PathLike, encoded as
// os.fsencode does (str names that are not UTF-8, as os.listdir returns
// them with surrogate escapes, become their original bytes), so that every
// file the OS can name can be opened. A NUL cannot be in a path.
class FsPath {
public:
    explicit FsPath(nb::handle object) {
        PyObject* fspath = PyOS_FSPath(object.ptr());  // str or bytes; TypeError for anything else
        if (!fspath) throw nb::python_error();
        PyObject* bytes = PyUnicode_Check(fspath) ? PyUnicode_EncodeFSDefault(fspath) : (Py_INCREF(fspath), fspath);
        Py_DECREF(fspath);
        if (!bytes) throw nb::python_error();
        char* data = nullptr;
        Py_ssize_t size = 0;
        PyBytes_AsStringAndSize(bytes, &data, &size);
        const std::string text(data, std::size_t(size));
        Py_DECREF(bytes);
        if (text.find('\0') != std::string::npos) {
            std::string shown;
            for (char c : text) shown += c == '\0' ? std::string("\\0") : std::string(1, c);
            throw kdskip::Error(kdskip::ErrorCode::Argument, shown + ": a path cannot contain a NUL byte");
        }
        path_ = std::filesystem::path(text);
    }
    const std::filesystem::path& operator*() const { return path_; }

private:
    std::filesystem::path path_;
};

std::optional<ScalarType> scalar_type_of(nb::dlpack::dtype d) {
    using C = nb::dlpack::dtype_code;
    if (d.lanes != 1) return std::nullopt;
    const auto code = static_cast<C>(d.code);
    if (code == C::UInt && d.bits == 8) return ScalarType::UInt8;
    if (code == C::Int && d.bits == 8) return ScalarType::Int8;
    if (code == C::UInt && d.bits == 16) return ScalarType::UInt16;
    if (code == C::Int && d.bits == 16) return ScalarType::Int16;
    if (code == C::Int && d.bits == 32) return ScalarType::Int32;
    if (code == C::Float && d.bits == 32) return ScalarType::Float32;
    if (code == C::Float && d.bits == 64) return ScalarType::Float64;
    return std::nullopt;
}

namespace field = kdskip::report::field;

// A JSON value of the report serialisers (src/tools/report.hpp) as Python
// data, so that the dicts Python gets have the CLI's field names and values.
nb::object to_python(const nlohmann::json& j) {
    switch (j.type()) {
        case nlohmann::json::value_t::object: {
            nb::dict d;
            for (const auto& [key, value] : j.items()) d[key.c_str()] = to_python(value);
            return d;
        }
        case nlohmann::json::value_t::array: {
            nb::list l;
            for (const auto& value : j) l.append(to_python(value));
            return l;
        }
        case nlohmann::json::value_t::string: return nb::str(j.get<std::string>().c_str());
        case nlohmann::json::value_t::boolean: return nb::bool_(j.get<bool>());
        case nlohmann::json::value_t::number_integer: return nb::int_(j.get<std::int64_t>());
        case nlohmann::json::value_t::number_unsigned: return nb::int_(j.get<std::uint64_t>());
        case nlohmann::json::value_t::number_float: return nb::float_(j.get<double>());
        default: return nb::none();
    }
}

// A numpy int64 array of the given shape that owns `data`.
nb::object int64_array(std::vector<std::int64_t>&& data, std::initializer_list<std::size_t> shape) {
    auto* heap = new std::vector<std::int64_t>(std::move(data));
    nb::capsule owner(heap, [](void* p) noexcept { delete static_cast<std::vector<std::int64_t>*>(p); });
    nb::ndarray<nb::numpy, std::int64_t> a(heap->data(), shape, owner);
    return nb::cast(a);
}

void push_box(std::vector<std::int64_t>& out, const kdskip::Box& b) {
    for (int a = 0; a < 3; ++a) out.push_back(b.lo[a]);
    for (int a = 0; a < 3; ++a) out.push_back(b.hi[a]);
}

// The tree as plain Python data: numpy arrays for the boxes (what renderers
// upload), a dict for the rest. The Python layer wraps it, with the C++ tree
// (its node buffer, save, header fields), in kdskip.Tree.
nb::dict tree_dict(const kdskip::Tree& tree) {
    std::vector<std::int64_t> nodes, leaves;
    nodes.reserve(tree.nodes.size() * 10);
    for (const auto& n : tree.nodes) {
        push_box(nodes, n.box);
        nodes.push_back(n.axis);
        nodes.push_back(n.axis >= 0 ? n.split : -1);
        nodes.push_back(n.child[0]);
        nodes.push_back(n.child[1]);
    }
    leaves.reserve(tree.leaves.size() * 6);
    for (const auto& b : tree.leaves) push_box(leaves, b);
    nb::dict d;
    d[field::grid_dims] = nb::make_tuple(tree.grid_dims[0], tree.grid_dims[1], tree.grid_dims[2]);
    d[field::occupied] = tree.occupied;
    d[field::nodes] = int64_array(std::move(nodes), {tree.nodes.size(), 10});
    d[field::leaves] = int64_array(std::move(leaves), {tree.leaves.size(), 6});
    return d;
}

// A built tree: its arrays, the C++ tree under "native", timings and memory.
nb::dict tree_dict(kdskip::Tree&& tree, const kdskip::PhaseTimes& t, std::size_t aux_bytes) {
    nb::dict d = tree_dict(tree);
    d["native"] = nb::cast(std::move(tree));
    d[field::timings_ms] = to_python(kdskip::report::timings_json(t));
    d[field::aux_bytes] = aux_bytes;
    return d;
}

// A volume's min and max (NaN ignored; None if all NaN), computed once, on
// first use: what tf_range "data" spreads a preset over.
class ValueRange {
public:
    std::optional<std::array<double, 2>> of(const kdskip::Volume& volume) {
        if (!known_) {
            nb::gil_scoped_release release;
            range_ = kdskip::value_range(volume);
            known_ = true;
        }
        return range_;
    }

private:
    std::optional<std::array<double, 2>> range_;
    bool known_ = false;
};

// A kdskip::Volume viewing a numpy array (which must outlive it).
kdskip::Volume volume_view(const VolumeArray& array, const std::array<double, 3>& spacing = {1.0, 1.0, 1.0}) {
    const auto type = scalar_type_of(array.dtype());
    if (!type) throw nb::type_error("kdskip: unsupported volume dtype (use uint8, int8, uint16, int16, int32, "
                                    "float32 or float64)");
    // numpy shape is (nz, ny, nx); kdskip dims are (nx, ny, nz).
    const kdskip::Dims dims{std::int64_t(array.shape(2)), std::int64_t(array.shape(1)), std::int64_t(array.shape(0))};
    kdskip::check_dims(dims, "volume");
    return kdskip::Volume::view(array.data(), dims, *type, spacing);
}

// A prepared builder over a volume that views a numpy array.
class PyBuilder {
public:
    PyBuilder(VolumeArray array, const std::string& mode, const std::string& builder, int threads)
        : array_(std::move(array)) {
        const auto m = kdskip::parse_mode(mode);
        if (!m) throw kdskip::Error("mode: unknown mode \"" + mode + "\" (voxel or cell)");
        volume_ = volume_view(array_);
        builder_ = kdskip::make_builder(builder, threads);
        nb::gil_scoped_release release;
        builder_->prepare(volume_, *m);
        prepare_ms_ = builder_->last_times().prepare;
    }

    nb::dict build(const kdskip::TransferFunction& tf, int dl, int leaf_div, int gain_div) {
        const kdskip::TreeParams params{dl, leaf_div, gain_div};
        kdskip::check_params(params);
        kdskip::Tree tree;
        kdskip::PhaseTimes times;
        std::size_t aux = 0;
        {
            nb::gil_scoped_release release;
            std::lock_guard<std::mutex> lock(mutex_);
            tree = builder_->build(tf, params);
            times = builder_->last_times();
            aux = builder_->aux_bytes();
        }
        times.prepare = prepare_ms_;
        return tree_dict(std::move(tree), times, aux);
    }

    std::optional<std::array<double, 2>> value_range() { return value_range_.of(volume_); }

    std::string name() const { return std::string(builder_->name()); }
    std::string mode() const { return std::string(kdskip::mode_name(builder_->mode())); }
    int threads() const { return builder_->threads(); }
    std::uintptr_t data_address() const { return reinterpret_cast<std::uintptr_t>(volume_.data()); }
    std::size_t aux_bytes() const { return builder_->aux_bytes(); }
    double prepare_ms() const { return prepare_ms_; }
    // The array the volume views (the caller's, or the contiguous copy made of it).
    nb::object array() const { return nb::cast(array_); }

private:
    VolumeArray array_;  // keeps the voxels alive; declared first, destroyed last
    kdskip::Volume volume_;
    std::unique_ptr<kdskip::Builder> builder_;
    std::mutex mutex_;
    double prepare_ms_ = 0;
    ValueRange value_range_;
};

// A renderer over a volume that views numpy arrays (as PyBuilder does): one
// array, or one per channel of a multi-channel volume, made by the front
// (include/kdskip/front.hpp): device gl in the process's headless context.
class PyRenderer {
public:
    PyRenderer(std::vector<VolumeArray> arrays, std::array<double, 3> spacing, const std::string& skip, int threads,
               const std::string& builder, const std::string& device, const std::string& sampling)
        : arrays_(std::move(arrays)), value_ranges_(arrays_.size()) {
        kdskip::RendererConfig config;
        config.device = kdskip::parse_device(device, "device");
        config.skip = kdskip::parse_skip_mode(skip, "skip");
        config.threads = threads;
        config.builder = builder;
        if (sampling == "nearest") config.sampling = kdskip::Sampling::Nearest;
        else if (sampling != "trilinear")
            throw kdskip::Error("sampling: expected trilinear or nearest, got " + sampling);
        kdskip::check_config(config);
        for (const VolumeArray& a : arrays_) volumes_.push_back(volume_view(a, spacing));
        kdskip::check_channels(volumes_);
        if (volumes_.size() > 1 && config.sampling == kdskip::Sampling::Nearest)
            throw kdskip::Error("labels: a label volume has one channel, got " + std::to_string(volumes_.size()));
        nb::gil_scoped_release release;
        renderer_ = volumes_.size() == 1 ? kdskip::make_renderer(volumes_[0], config)
                                         : kdskip::make_renderer(volumes_, config);
    }

    // All channels' TF (channel < 0), or one channel's.
    void set_transfer_function(const kdskip::TransferFunction& tf, int dl, int leaf_div, int gain_div, int channel) {
        const kdskip::TreeParams params{dl, leaf_div, gain_div};
        kdskip::check_params(params);
        if (channel >= int(volumes_.size()))
            throw kdskip::Error("channel " + std::to_string(channel) + ": the volume has " +
                                std::to_string(volumes_.size()) + " channel(s)");
        nb::gil_scoped_release release;
        std::lock_guard<std::mutex> lock(mutex_);
        if (channel < 0) renderer_->set_transfer_function(tf, params);
        else renderer_->set_transfer_function(channel, tf, params);
        has_tf_ = true;
    }

    // (H, W, 4) uint8 image and the frame's statistics.
    nb::tuple render(int width, int height, double azimuth, double elevation, std::optional<double> distance,
                     double fov, bool ortho, double step, bool shading, bool transparent, bool draw_boxes,
                     bool count_occupied) {
        kdskip::Camera camera;
        camera.azimuth = azimuth;
        camera.elevation = elevation;
        camera.distance = distance;
        camera.fov = fov;
        camera.ortho = ortho;
        kdskip::RenderOptions options;
        options.width = width;
        options.height = height;
        options.step = step;
        options.shading = shading;
        options.transparent = transparent;
        options.count_occupied = count_occupied;
        kdskip::check_render_input(camera, options);
        if (!has_tf_) throw kdskip::Error("render: no transfer function set");
        if (draw_boxes && renderer_->config().skip == kdskip::Skip::None)
            throw kdskip::Error("draw_boxes needs skip \"kdtree\", \"grid\" or \"hybrid\"");
        auto* image = new kdskip::Image();
        nb::capsule owner(image, [](void* p) noexcept { delete static_cast<kdskip::Image*>(p); });
        kdskip::FrameStats stats;
        {
            nb::gil_scoped_release release;
            std::lock_guard<std::mutex> lock(mutex_);
            *image = renderer_->render(camera, options, &stats);
            if (draw_boxes) renderer_->draw_boxes(*image, camera);
        }
        nb::ndarray<nb::numpy, std::uint8_t, nb::ndim<3>> a(
            image->rgba.data(), {std::size_t(image->height), std::size_t(image->width), std::size_t(4)}, owner);
        namespace field = kdskip::report::field;
        nlohmann::json j = kdskip::report::render_stats_json(stats);
        j[field::device] = device();
        if (renderer_->config().device == kdskip::Device::Gl) {
            const kdskip::GlDetails gl = renderer_->gl_details();
            j[field::gl_renderer] = gl.renderer;
            j[field::gpu_frame_ms] = stats.frame_ms;
            j[field::dispatch_ms] = stats.dispatch_ms;
            j[field::volume_upload_ms] = gl.volume_upload_ms;
            j[field::tf_upload_ms] = gl.tf_upload_ms;
        }
        return nb::make_tuple(nb::cast(a), to_python(j));
    }

    std::optional<std::array<double, 2>> value_range(int channel) {
        if (channel < 0 || channel >= int(volumes_.size()))
            throw kdskip::Error("value_range: no channel " + std::to_string(channel));
        return value_ranges_[std::size_t(channel)].of(volumes_[std::size_t(channel)]);
    }
    int channels() const { return int(volumes_.size()); }

    std::string skip() const { return std::string(kdskip::skip_name(renderer_->config().skip)); }
    int threads() const { return renderer_->threads(); }
    double prepare_ms() const { return renderer_->prepare_ms(); }
    double build_ms() const { return renderer_->build_ms(); }
    std::int64_t boxes() const { return renderer_->boxes(); }
    std::string device() const { return std::string(kdskip::device_name(renderer_->config().device)); }
    std::uintptr_t data_address() const { return reinterpret_cast<std::uintptr_t>(volumes_[0].data()); }

private:
    std::vector<VolumeArray> arrays_;  // keep the voxels alive; declared first, destroyed last
    std::vector<kdskip::Volume> volumes_;
    std::unique_ptr<kdskip::VolumeRenderer> renderer_;
    std::mutex mutex_;
    bool has_tf_ = false;
    std::vector<ValueRange> value_ranges_;
};

// kdskip.load's and kdskip.inspect's keywords (checked in _volume.py first).
struct PyLoadOptions {
    std::optional<std::array<std::int64_t, 3>> dims;
    std::optional<std::string> type, array;
    std::optional<std::uint64_t> max_memory;
    std::optional<std::int64_t> channel, time;
    std::optional<std::array<double, 3>> spacing;
    std::optional<std::string> series;
    std::optional<int> level;

    kdskip::LoadOptions options() const {
        kdskip::LoadOptions opt;
        opt.array = array;
        opt.max_memory = max_memory;
        if (dims.has_value() != type.has_value())
            throw kdskip::Error("load: dims and dtype go together: give both or neither");
        if (type) {
            opt.type = kdskip::parse_scalar_type(*type);
            if (!opt.type) throw kdskip::Error("load: unknown scalar type \"" + *type + "\"");
            opt.dims = *dims;
        }
        opt.channel = channel;
        opt.time = time;
        if (spacing) kdskip::check_spacing(*spacing, "load: spacing");
        opt.spacing = spacing;
        opt.series = series;
        opt.level = level;
        return opt;
    }
};

// read(path, options) of a volume file, the GIL released: what load,
// load_channels and inspect do with the file.
template <class Read>
auto read_file(nb::handle path_object, const PyLoadOptions& o, Read&& read) {
    const FsPath path(path_object);
    const kdskip::LoadOptions opt = o.options();
    nb::gil_scoped_release release;
    return read(*path, opt);
}

// inspect_volume as a dict: format, axes [(name, size)] slowest first, dtype,
// spacing (x, y, z), details [str].
nb::dict inspect(nb::handle path_object, const PyLoadOptions& o) {
    const kdskip::VolumeFileInfo info = read_file(path_object, o, kdskip::inspect_volume);
    nb::list axes;
    for (const kdskip::FileAxis& a : info.axes) axes.append(nb::make_tuple(std::string(kdskip::axis_name(a.kind)), a.size));
    nb::dict d;
    d["format"] = info.format;
    d["axes"] = axes;
    d["dtype"] = std::string(kdskip::scalar_name(info.type));
    d["spacing"] = nb::make_tuple(info.spacing[0], info.spacing[1], info.spacing[2]);
    d["details"] = info.details;
    return d;
}

// A loaded volume as a numpy array (shape (nz, ny, nx)) that owns the voxels.
nb::object numpy_array(kdskip::Volume&& loaded) {
    auto* volume = new kdskip::Volume(std::move(loaded));
    nb::capsule owner(volume, [](void* p) noexcept { delete static_cast<kdskip::Volume*>(p); });
    const auto& d = volume->dims();
    return kdskip::dispatch_scalar(volume->type(), [&](auto t) -> nb::object {
        using T = decltype(t);
        nb::ndarray<nb::numpy, T, nb::ndim<3>> a(volume->mutable_as<T>(),
                                                 {std::size_t(d[2]), std::size_t(d[1]), std::size_t(d[0])}, owner);
        return nb::cast(a);
    });
}

nb::tuple spacing_tuple(const kdskip::Volume& volume) {
    const auto& s = volume.spacing();
    return nb::make_tuple(s[0], s[1], s[2]);
}

// load_volume: (array, spacing).
nb::tuple load(nb::handle path_object, const PyLoadOptions& o) {
    kdskip::Volume volume = read_file(path_object, o, kdskip::load_volume);
    const nb::tuple spacing = spacing_tuple(volume);
    return nb::make_tuple(numpy_array(std::move(volume)), spacing);
}

// load_channels: ([array per channel], spacing).
nb::tuple load_channels(nb::handle path_object, const PyLoadOptions& o, const std::vector<int>& channels) {
    std::vector<kdskip::Volume> volumes = read_file(path_object, o, [&](const auto& path, const auto& opt) {
        return kdskip::load_channels(path, opt, channels);
    });
    const nb::tuple spacing = spacing_tuple(volumes.at(0));
    nb::list arrays;
    for (kdskip::Volume& v : volumes) arrays.append(numpy_array(std::move(v)));
    return nb::make_tuple(arrays, spacing);
}

// kdskip.Label(id, name=..., ...): what is not given is default_label(id)'s,
// as in a label table's JSON.
kdskip::Label make_label(std::int64_t id, std::optional<std::string> name, std::optional<std::array<double, 3>> color,
                         std::optional<double> opacity, std::optional<bool> visible) {
    kdskip::Label l = kdskip::LabelTable::default_label(id);
    if (name) l.name = *name;
    if (color) l.color = *color;
    if (opacity) l.opacity = *opacity;
    if (visible) l.visible = *visible;
    return l;
}

// kdskip.LabelTable(labels): each a kdskip.Label or a dict of its fields.
kdskip::LabelTable make_label_table(nb::iterable labels) {
    static const char* const keys[] = {"id", "name", "color", "opacity", "visible"};
    const nb::handle label_type = nb::type<kdskip::Label>();
    std::vector<kdskip::Label> out;
    for (nb::handle item : labels) {
        const std::string where = "LabelTable: label " + std::to_string(out.size());
        if (nb::isinstance<nb::dict>(item)) {
            const auto d = nb::borrow<nb::dict>(item);
            for (auto [key, value] : d) {
                const std::string k = nb::cast<std::string>(nb::str(key));
                if (std::find(std::begin(keys), std::end(keys), k) == std::end(keys))
                    throw kdskip::Error(where + ": unknown key \"" + k + "\" (id, name, color, opacity, visible)");
            }
            if (!d.contains("id")) throw kdskip::Error(where + ": no \"id\"");
            out.push_back(nb::cast<kdskip::Label>(label_type(**d)));
        } else if (nb::isinstance<kdskip::Label>(item)) {
            out.push_back(nb::cast<kdskip::Label>(item));
        } else {
            throw nb::type_error((where + ": expected a kdskip.Label or a dict, got " +
                                  nb::cast<std::string>(nb::str(item.type().attr("__name__")))).c_str());
        }
    }
    return kdskip::LabelTable(std::move(out));
}

std::string label_repr(const kdskip::Label& l) {
    std::ostringstream out;
    out << "kdskip.Label(" << l.id << ", \"" << l.name << "\", #" << std::hex << std::setfill('0');
    for (double c : l.color) out << std::setw(2) << int(c * 255 + 0.5);
    out << std::dec << ", opacity " << l.opacity << (l.visible ? "" : ", hidden") << ")";
    return out.str();
}

// label_counts of a volume: (ids, voxel counts), int64 numpy arrays.
nb::tuple label_counts(const VolumeArray& array, int threads) {
    const kdskip::Volume volume = volume_view(array);
    std::vector<kdskip::LabelCount> counts;
    {
        nb::gil_scoped_release release;
        counts = kdskip::label_counts(volume, threads);
    }
    std::vector<std::int64_t> ids, voxels;
    for (const auto& c : counts) {
        ids.push_back(c.id);
        voxels.push_back(c.voxels);
    }
    return nb::make_tuple(int64_array(std::move(ids), {counts.size()}),
                          int64_array(std::move(voxels), {counts.size()}));
}

// The library's defaults (kdskip/builder.hpp, tree.hpp, render.hpp), which
// the Python API's signatures take: {"builder", "build": {...}, "render": {...}}.
nb::dict defaults() {
    auto tree = [](nb::dict& d, const kdskip::TreeParams& p) {
        d["dl"] = p.dl;
        d["leaf_div"] = p.leaf_div;
        d["gain_div"] = p.gain_div;
    };
    nb::dict build;
    build["mode"] = std::string(kdskip::mode_name(kdskip::kDefaultMode));
    tree(build, kdskip::TreeParams{});
    nb::dict d;
    d["builder"] = std::string(kdskip::kDefaultBuilder);
    d["max_threads"] = kdskip::kMaxThreads;
    d["tf_range"] = kdskip::TfRange{kdskip::kDefaultTfRange}.str();
    d["build"] = build;
    const kdskip::Camera camera;
    const kdskip::RenderOptions options;
    nb::dict render;
    render["skip"] = std::string(kdskip::skip_name(kdskip::kDefaultSkip));
    render["mode"] = std::string(kdskip::mode_name(kdskip::render_mode(kdskip::Sampling::Trilinear)));  // of its trees (label volumes: "label")
    tree(render, kdskip::kRenderTreeParams);
    render["size"] = nb::make_tuple(options.width, options.height);
    render["camera"] = nb::make_tuple(camera.azimuth, camera.elevation);
    render["fov"] = camera.fov;
    render["ortho"] = camera.ortho;
    render["step"] = options.step;
    render["shading"] = options.shading;
    render["transparent"] = options.transparent;
    d["render"] = render;
    return d;
}

}  // namespace

NB_MODULE(_kdskip, m) {
    m.doc() = "Native core of kdskip (use the kdskip package, not this module).";
    unsupported_error = PyErr_NewExceptionWithDoc(
        "kdskip.UnsupportedError",
        "Valid input that kdskip does not handle (a file type, encoding or version): a ValueError and a "
        "NotImplementedError.",
        nb::make_tuple(nb::handle(PyExc_ValueError), nb::handle(PyExc_NotImplementedError)).ptr(), nullptr);
    m.attr("UnsupportedError") = nb::handle(unsupported_error);
    nb::register_exception_translator(translate_error);
    // For the tests of the mapping: raises the exception a kdskip::Error of
    // this code (its name, as kdskip::error_code_name gives it) becomes.
    m.def("_raise_error", [](const std::string& code, const std::string& message) {
        for (auto c : kdskip::kErrorCodes)
            if (kdskip::error_code_name(c) == code) throw kdskip::Error(c, message);
        throw kdskip::Error(kdskip::ErrorCode::Internal, "_raise_error: unknown code \"" + code + "\"");
    }, "code"_a, "message"_a);

    nb::class_<kdskip::TransferFunction>(m, "TransferFunction",
                                         "A transfer function: opacity (and colour) as a function of the value.")
        .def_static(
            "from_points",
            [](const std::vector<std::array<double, 2>>& opacity, const std::vector<std::array<double, 4>>& colors) {
                std::vector<kdskip::OpacityPoint> o;
                for (const auto& p : opacity) o.push_back({p[0], p[1]});
                std::vector<kdskip::ColorPoint> c;
                for (const auto& p : colors) c.push_back({p[0], p[1], p[2], p[3]});
                return kdskip::TransferFunction::from_points(std::move(o), std::move(c));
            },
            "opacity"_a, "colors"_a = std::vector<std::array<double, 4>>{},
            "Opacity points (x, alpha), piecewise linear and clamped; colour points (x, r, g, b).")
        .def_static("alpha_range", &kdskip::TransferFunction::alpha_range, "lo"_a, "hi"_a,
                    "Opacity 1 for lo <= value <= hi, else 0.")
        .def_static(
            "parse_paraview",
            [](const std::string& json, std::optional<std::string> name, const std::string& source) {
                return kdskip::TransferFunction::parse_paraview(json, name, source);
            },
            "json"_a, "name"_a = nb::none(), "source"_a = "transfer function",
            "A ParaView JSON preset (array of presets or one preset object), the first unless `name` picks one.")
        .def_static(
            "load_paraview",
            [](nb::handle path, std::optional<std::string> name) {
                return kdskip::TransferFunction::load_paraview(*FsPath(path), name);
            },
            "path"_a, "name"_a = nb::none(), "A ParaView JSON preset file.")
        .def(
            "mapped",
            [](const kdskip::TransferFunction& tf, const std::string& range,
               std::optional<std::array<double, 2>> values) {
                return tf.mapped(kdskip::TfRange::parse(range, "tf_range"), values);
            },
            "range"_a, "values"_a = nb::none(),
            "The TF placed on a volume's values (min, max) as tf_range asks: \"auto\", \"data\", \"preset\" or "
            "\"LO:HI\" (TransferFunction::mapped).")
        .def("rescaled", &kdskip::TransferFunction::rescaled, "lo"_a, "hi"_a,
             "Opacity and colour points each spread from their own first..last position over [lo, hi] (ParaView's "
             "RescaleTransferFunction).")
        .def_prop_ro("maps_to_data", &kdskip::TransferFunction::maps_to_data,
                     "Whether tf_range \"auto\" spreads it over a volume's values (a preset with points in [0, 1]).")
        .def(
            "visibility_warning",
            [](const kdskip::TransferFunction& tf, const std::array<double, 2>& values) {
                return escaped_text(tf.visibility_warning(values));
            },
            "values"_a,
             "Why the TF makes nothing or everything visible over the values (min, max); empty if neither.")
        .def("to_paraview", &kdskip::TransferFunction::to_paraview,
             "The TF as ParaView JSON preset text (an alpha range as its points), which parse_paraview reads back.")
        .def("tinted", &kdskip::TransferFunction::tinted, "rgb"_a,
             "The same TF in one colour (its colour points replaced by rgb; opacity as it is).")
        .def("alpha", &kdskip::TransferFunction::alpha, "value"_a, "Opacity at a value (NaN: 0).")
        .def("color", &kdskip::TransferFunction::color, "value"_a, "RGB in [0, 1] at a value.")
        .def("visible_at", &kdskip::TransferFunction::visible_at, "value"_a, "Is alpha(value) > 0?")
        .def("visible_set_hash", &kdskip::TransferFunction::visible_set_hash,
             "64-bit FNV-1a hash of the visible set (docs/tree-format.md); what a tree file records.")
        .def_prop_ro(
            "visible",
            [](const kdskip::TransferFunction& tf) {
                std::vector<std::tuple<double, double, bool, bool>> out;
                for (const auto& i : tf.visible()) out.emplace_back(i.lo, i.hi, i.lo_closed, i.hi_closed);
                return out;
            },
            "The visible set {s : alpha(s) > 0}: sorted (lo, hi, lo_closed, hi_closed) intervals.")
        .def_prop_ro(
            "opacity_points",
            [](const kdskip::TransferFunction& tf) {
                std::vector<std::array<double, 2>> out;
                for (const auto& p : tf.opacity_points()) out.push_back({p.x, p.alpha});
                return out;
            },
            "The opacity points (x, alpha), sorted by x.")
        .def_prop_ro(
            "color_points",
            [](const kdskip::TransferFunction& tf) {
                std::vector<std::array<double, 4>> out;
                for (const auto& p : tf.color_points()) out.push_back({p.x, p.r, p.g, p.b});
                return out;
            },
            "The colour points (x, r, g, b).")
        .def_prop_ro("name", [](const kdskip::TransferFunction& tf) { return escaped_text(tf.name()); }, "Preset name or label.")
        .def("__repr__", [](const kdskip::TransferFunction& tf) {
            return escaped_text("kdskip.TransferFunction(" + (tf.name().empty() ? std::string("unnamed") : tf.name()) +
                                ", " + std::to_string(tf.visible().size()) + " visible interval(s))");
        });

    nb::class_<kdskip::Tree>(m, "Tree", "A k-d tree as the C++ library holds it (kdskip.Tree wraps it).")
        .def_static(
            "load",
            [](nb::handle path_object) {
                const FsPath path(path_object);
                nb::gil_scoped_release release;
                return kdskip::Tree::load(*path);
            },
            "path"_a, "Read a tree file (docs/tree-format.md); every check of the format applies.")
        .def_static(
            "from_bytes",
            [](nb::bytes data, const std::string& where) {
                const auto* p = static_cast<const std::byte*>(static_cast<const void*>(data.c_str()));
                return kdskip::Tree::from_bytes({p, data.size()}, where);
            },
            "data"_a, "where"_a = "tree bytes", "A tree from the bytes of a tree file.")
        .def(
            "save",
            [](const kdskip::Tree& t, nb::handle path_object, bool overwrite) {
                const FsPath path(path_object);
                nb::gil_scoped_release release;
                t.save(*path, overwrite);
            },
            "path"_a, "overwrite"_a = false, "Write a tree file (atomically; never replaces a file unless overwrite).")
        .def(
            "to_bytes",
            [](const kdskip::Tree& t) {
                const auto b = t.to_bytes();
                return nb::bytes(reinterpret_cast<const char*>(b.data()), b.size());
            },
            "The bytes of the tree file.")
        // The node buffer itself, (n, 10) int32, read-only, kept alive by
        // the tree: kdskip.Tree.nodes_array views it as NODE_RECORD_DTYPE.
        .def_prop_ro(
            "node_words",
            [](nb::handle self) {
                const auto& t = nb::cast<const kdskip::Tree&>(self);
                static_assert(sizeof(kdskip::Node) == 10 * sizeof(std::int32_t));
                return nb::ndarray<nb::numpy, const std::int32_t, nb::ndim<2>>(
                    reinterpret_cast<const std::int32_t*>(t.nodes.data()), {t.nodes.size(), std::size_t(10)}, self);
            })
        .def_prop_ro("node_address", [](const kdskip::Tree& t) { return reinterpret_cast<std::uintptr_t>(t.nodes.data()); },
                     "Address of the node buffer.")
        .def_prop_ro("mode", [](const kdskip::Tree& t) { return std::string(kdskip::mode_name(t.built_with.mode)); })
        .def_prop_ro("params",
                     [](const kdskip::Tree& t) {
                         const auto& p = t.built_with.params;
                         nb::dict d;
                         d["dl"] = p.dl;
                         d["leaf_div"] = p.leaf_div;
                         d["gain_div"] = p.gain_div;
                         return d;
                     })
        .def_prop_ro("tf_hash", [](const kdskip::Tree& t) { return t.built_with.tf_hash; })
        .def_prop_ro("volume_dims", [](const kdskip::Tree& t) { return t.built_with.volume_dims; })
        .def_prop_ro("volume_type",
                     [](const kdskip::Tree& t) -> std::optional<std::string> {
                         if (!t.built_with.volume_type) return std::nullopt;
                         return std::string(kdskip::scalar_name(*t.built_with.volume_type));
                     })
        .def_prop_ro("depth", &kdskip::Tree::depth);

    nb::class_<PyBuilder>(m, "Builder", "A builder prepared for one volume (a numpy array it views).")
        .def(nb::init<VolumeArray, const std::string&, const std::string&, int>(), "array"_a, "mode"_a,
             "builder"_a, "threads"_a)
        .def("build", &PyBuilder::build, "tf"_a, "dl"_a, "leaf_div"_a, "gain_div"_a,
             "Build the tree for a TF; returns its arrays and timings as a dict.")
        .def_prop_ro("name", &PyBuilder::name)
        .def_prop_ro("mode", &PyBuilder::mode)
        .def_prop_ro("threads", &PyBuilder::threads)
        .def_prop_ro("data_address", &PyBuilder::data_address, "Address of the voxels the C++ side reads.")
        .def_prop_ro("aux_bytes", &PyBuilder::aux_bytes)
        .def_prop_ro("prepare_ms", &PyBuilder::prepare_ms)
        .def_prop_ro("value_range", &PyBuilder::value_range, "The volume's (min, max), NaN ignored; None if all NaN.")
        .def_prop_ro("array", &PyBuilder::array);

    nb::class_<PyRenderer>(m, "Renderer",
                           "A ray caster prepared for one volume (numpy arrays it views: one, or one per channel).")
        .def(nb::init<std::vector<VolumeArray>, std::array<double, 3>, const std::string&, int, const std::string&,
                      const std::string&, const std::string&>(),
             "arrays"_a, "spacing"_a, "skip"_a, "threads"_a, "builder"_a, "device"_a = "cpu",
             "sampling"_a = "trilinear")
        .def("set_transfer_function", &PyRenderer::set_transfer_function, "tf"_a, "dl"_a, "leaf_div"_a,
             "gain_div"_a, "channel"_a = -1, "Every channel's TF (channel -1), or one channel's.")
        .def("render", &PyRenderer::render, "width"_a, "height"_a, "azimuth"_a, "elevation"_a, "distance"_a,
             "fov"_a, "ortho"_a, "step"_a, "shading"_a, "transparent"_a, "draw_boxes"_a, "count_occupied"_a = false)
        .def_prop_ro("skip", &PyRenderer::skip)
        .def_prop_ro("threads", &PyRenderer::threads)
        .def_prop_ro("prepare_ms", &PyRenderer::prepare_ms)
        .def_prop_ro("build_ms", &PyRenderer::build_ms)
        .def_prop_ro("boxes", &PyRenderer::boxes)
        .def_prop_ro("device", &PyRenderer::device)
        .def_prop_ro("channels", &PyRenderer::channels)
        .def("value_range", &PyRenderer::value_range, "channel"_a = 0,
             "A channel's (min, max), NaN ignored; None if all NaN.")
        .def_prop_ro("data_address", &PyRenderer::data_address);

    nb::class_<kdskip::Label>(m, "Label",
                              "One entry of a label table: id, name, colour (RGB in [0, 1]), opacity, visibility. "
                              "What is not given is the default entry's (LabelTable.default_label).")
        .def(nb::new_(&make_label), "id"_a, "name"_a = nb::none(), "color"_a = nb::none(), "opacity"_a = nb::none(),
             "visible"_a = nb::none())
        .def_rw("id", &kdskip::Label::id)
        .def_rw("name", &kdskip::Label::name)
        .def_rw("color", &kdskip::Label::color)
        .def_rw("opacity", &kdskip::Label::opacity)
        .def_rw("visible", &kdskip::Label::visible)
        .def("__eq__", [](const kdskip::Label& a, const kdskip::Label& b) {
            return a.id == b.id && a.name == b.name && a.color == b.color && a.opacity == b.opacity &&
                   a.visible == b.visible;
        })
        .def("__repr__", [](const kdskip::Label& l) { return escaped_text(label_repr(l)); });

    nb::class_<kdskip::LabelTable>(
        m, "LabelTable",
        "A label table (docs/labels.md): per label id a name, colour, opacity and visibility, sorted by id.\n\n"
        "LabelTable(labels) takes kdskip.Label entries or dicts {\"id\", \"name\", \"color\", \"opacity\", "
        "\"visible\"} (what an entry leaves out is the default entry's); LabelTable.load(path) reads kdskip JSON, "
        "ITK-SNAP label descriptions or FreeSurfer colour tables; LabelTable.for_ids(ids) makes the default table.\n"
        "table[id] is a copy of an entry: edit with set_visible, set_opacity, set_color, show_only.")
        .def(nb::new_(&make_label_table), "labels"_a)
        .def_static("default_label", &kdskip::LabelTable::default_label, "id"_a,
                    "The entry kdskip makes up for an id: \"label ID\", shown, a colour of the id alone (id 0: "
                    "\"background\", hidden).")
        .def_static("for_ids", &kdskip::LabelTable::for_ids, "ids"_a, "default_label() for each distinct id.")
        .def_static(
            "parse",
            [](const std::string& text, const std::string& source) { return kdskip::LabelTable::parse(text, source); },
            "text"_a, "source"_a = "label table",
            "A table from the text of a file: kdskip JSON, ITK-SNAP or FreeSurfer, told by content.")
        .def_static(
            "load", [](nb::handle path) { return kdskip::LabelTable::load(*FsPath(path)); }, "path"_a,
            "A table file: kdskip JSON (also any .json name), ITK-SNAP or FreeSurfer, told by content.")
        .def_prop_ro("labels", &kdskip::LabelTable::labels, "The entries (copies), sorted by id.")
        .def("__len__", &kdskip::LabelTable::size)
        .def("__contains__",
             [](const kdskip::LabelTable& t, nb::handle id) {
                 // Any integer (numpy's too); other objects are simply not ids.
                 if (PyBool_Check(id.ptr()) || !PyIndex_Check(id.ptr())) return false;
                 const nb::object index = nb::steal(PyNumber_Index(id.ptr()));
                 if (!index.is_valid()) throw nb::python_error();
                 int overflow = 0;
                 const long long v = PyLong_AsLongLongAndOverflow(index.ptr(), &overflow);
                 return overflow == 0 && t.find(v) != nullptr;
             })
        .def("__getitem__",
             [](const kdskip::LabelTable& t, std::int64_t id) {
                 const kdskip::Label* l = t.find(id);
                 if (!l) throw nb::key_error(("no label " + std::to_string(id) + " in the table").c_str());
                 return *l;
             })
        .def("__iter__", [](nb::handle self) { return nb::iter(self.attr("labels")); })
        .def("set_visible", &kdskip::LabelTable::set_visible, "id"_a, "visible"_a)
        .def("set_opacity", &kdskip::LabelTable::set_opacity, "id"_a, "opacity"_a)
        .def("set_color", &kdskip::LabelTable::set_color, "id"_a, "color"_a)
        .def("show_only", &kdskip::LabelTable::show_only, "ids"_a,
             "Every entry visible iff its id is one of ids (ids without an entry are ignored).")
        .def("visible_ids", &kdskip::LabelTable::visible_ids, "The ids shown (visible, opacity > 0), sorted.")
        .def("completed", &kdskip::LabelTable::completed, "ids"_a,
             "This table plus the default entry of each id of ids it lacks (shown: drawn, not silently hidden).")
        .def("to_json", &kdskip::LabelTable::to_json, "kdskip's JSON, which parse reads back to the same table.")
        .def(
            "save_json",
            [](const kdskip::LabelTable& t, nb::handle path, bool overwrite) { t.save_json(*FsPath(path), overwrite); },
            "path"_a, "overwrite"_a = false, "to_json() to a file (atomically; an existing one only if overwrite).")
        .def(
            "transfer_function",
            [](const kdskip::LabelTable& t, std::optional<std::vector<std::int64_t>> present) {
                return t.transfer_function(present ? &*present : nullptr);
            },
            "present"_a = nb::none(),
            "The table as a TransferFunction over label ids (only the ids of `present`, when given); for "
            "nearest-voxel rendering, never to be rescaled to the data.")
        .def("__eq__",
             [](const kdskip::LabelTable& a, const kdskip::LabelTable& b) { return a.to_json() == b.to_json(); })
        .def("__repr__", [](const kdskip::LabelTable& t) {
            return "kdskip.LabelTable(" + std::to_string(t.size()) + " labels, " +
                   std::to_string(t.visible_ids().size()) + " shown)";
        });
    m.def("label_counts", &label_counts, "array"_a, "threads"_a,
          "The distinct values of an integer volume and their voxel counts: (ids, counts), int64, sorted by id.");

    m.def(
        "tree_arrays", [](const kdskip::Tree& t) { return tree_dict(t); }, "tree"_a,
        "The arrays and counts of a tree from elsewhere (a file), as Builder.build gives them.");
    nb::class_<PyLoadOptions>(m, "LoadOptions")
        .def(nb::init<>())
        .def_rw("dims", &PyLoadOptions::dims)
        .def_rw("dtype", &PyLoadOptions::type)
        .def_rw("array", &PyLoadOptions::array)
        .def_rw("max_memory", &PyLoadOptions::max_memory)
        .def_rw("channel", &PyLoadOptions::channel)
        .def_rw("time", &PyLoadOptions::time)
        .def_rw("spacing", &PyLoadOptions::spacing)
        .def_rw("series", &PyLoadOptions::series)
        .def_rw("level", &PyLoadOptions::level);
    m.def("load", &load, "path"_a, "options"_a,
          "Load a volume file: (array of shape (nz, ny, nx), spacing (sx, sy, sz)).");
    m.def("load_channels", &load_channels, "path"_a, "options"_a, "channels"_a,
          "Load channels of a multi-channel file ([] for all): ([array (nz, ny, nx) per channel], spacing).");
    m.attr("max_channels") = kdskip::kMaxChannels;
    m.def("channel_color", &kdskip::channel_color, "channel"_a,
          "The colour of a multi-channel volume's channel whose TF brings none.");
    m.def("inspect", &inspect, "path"_a, "options"_a,
          "A volume file's format, axes, dtype, spacing and details, its voxels unread.");
    m.def("parse_memory_size", &kdskip::parse_memory_size, "text"_a,
          "Bytes of a size such as \"4G\" or \"512M\" (binary units), or None.");
    m.def("builder_names", &kdskip::builder_names, "Names of the builders.");
    m.attr("default_builder") = std::string(kdskip::kDefaultBuilder);
    m.def("default_threads", &kdskip::default_threads, "Threads used when none are asked for.");
    m.attr("__version__") = kdskip::kVersion;
    m.attr("defaults") = defaults();
}
