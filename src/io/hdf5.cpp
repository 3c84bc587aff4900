// SPDX-License-Identifier: Apache-2.0
// HDF5 datasets through libhdf5 (serial): one dataset of a file, 3-D (z, y,
// x: numpy's order, x fastest) or 4-/5-D with its axes named by h5py's
// dimension labels (DIMENSION_LABELS: t, c, z, y, x), of which one channel
// and time step are read (a hyperslab: only that plane). Contiguous,
// compact or chunked storage, every filter the library can decode (gzip,
// shuffle, szip, fletcher32); libhdf5 converts the byte order. Spacing from
// an element_size_um attribute (z, y, x; ilastik's and Fiji's convention).
#include <hdf5.h>

#include <algorithm>
#include <cstring>
#include <mutex>
#include <utility>

#include "io/detail.hpp"
#include "io/formats.hpp"
#include "util/text.hpp"

namespace kdskip::io_detail {

namespace {

// Datasets listed at most (a file of millions of datasets is not a volume).
constexpr std::size_t kMaxListed = 10000;
// In a message, the first few of them.
constexpr std::size_t kMaxNamed = 8;

// The serial libhdf5 is not thread-safe: every use of it by this reader is
// one critical section.
std::mutex& library_mutex() {
    static std::mutex m;
    return m;
}

// libhdf5's automatic printing of its error stack, off while this reader
// runs (the stack's innermost message goes into our error instead) and put
// back afterwards: the setting is the process's, not ours.
class QuietErrors {
public:
    QuietErrors() {
        H5Eget_auto2(H5E_DEFAULT, &func_, &data_);
        H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    }
    ~QuietErrors() { H5Eset_auto2(H5E_DEFAULT, func_, data_); }
    QuietErrors(const QuietErrors&) = delete;
    QuietErrors& operator=(const QuietErrors&) = delete;

private:
    H5E_auto2_t func_ = nullptr;
    void* data_ = nullptr;
};

// The innermost (most specific) message of libhdf5's error stack, which is
// then cleared: "truncated file: eof = 800, sblock->base_addr = 0, ...".
std::string library_error() {
    std::string message;
    H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, [](unsigned, const H5E_error2_t* e, void* out) -> herr_t {
        auto* m = static_cast<std::string*>(out);
        if (m->empty() && e->desc) *m = e->desc;
        return 0;
    }, &message);
    H5Eclear2(H5E_DEFAULT);
    return message.empty() ? "unknown HDF5 error" : message;
}

// An identifier of libhdf5 (file, dataset, dataspace, ...), released once.
class Id {
public:
    explicit Id(hid_t id = H5I_INVALID_HID) : id_(id) {}
    ~Id() {
        if (id_ >= 0) H5Idec_ref(id_);
    }
    Id(Id&& o) noexcept : id_(std::exchange(o.id_, H5I_INVALID_HID)) {}
    Id& operator=(Id&& o) noexcept {
        std::swap(id_, o.id_);
        return *this;
    }
    hid_t get() const { return id_; }
    bool ok() const { return id_ >= 0; }

private:
    hid_t id_;
};

// The kdskip type of a dataset's type and the native memory type to read it
// as (libhdf5 converts the byte order), if it is one of the seven exactly.
struct Native {
    ScalarType type;
    hid_t memory;
};
std::optional<Native> native_type(hid_t t) {
    const std::size_t size = H5Tget_size(t);
    switch (H5Tget_class(t)) {
        case H5T_INTEGER: {
            // Every bit a value bit, in a plain byte order (no padding, no VAX).
            const H5T_order_t order = H5Tget_order(t);
            if (H5Tget_precision(t) != 8 * size || H5Tget_offset(t) != 0 ||
                (size > 1 && order != H5T_ORDER_LE && order != H5T_ORDER_BE))
                return std::nullopt;
            const bool sign = H5Tget_sign(t) == H5T_SGN_2;
            if (size == 1) return sign ? Native{ScalarType::Int8, H5T_NATIVE_SCHAR} : Native{ScalarType::UInt8, H5T_NATIVE_UCHAR};
            if (size == 2) return sign ? Native{ScalarType::Int16, H5T_NATIVE_SHORT} : Native{ScalarType::UInt16, H5T_NATIVE_USHORT};
            if (size == 4 && sign) return Native{ScalarType::Int32, H5T_NATIVE_INT32};
            return std::nullopt;
        }
        case H5T_FLOAT:
            if (H5Tequal(t, H5T_IEEE_F32LE) > 0 || H5Tequal(t, H5T_IEEE_F32BE) > 0) return Native{ScalarType::Float32, H5T_NATIVE_FLOAT};
            if (H5Tequal(t, H5T_IEEE_F64LE) > 0 || H5Tequal(t, H5T_IEEE_F64BE) > 0) return Native{ScalarType::Float64, H5T_NATIVE_DOUBLE};
            return std::nullopt;
        default:
            return std::nullopt;
    }
}

// A type as numpy would name it: "uint16", "float16", "compound", "bool".
std::string type_name(hid_t t) {
    const std::size_t bits = 8 * H5Tget_size(t);
    std::string name;
    switch (H5Tget_class(t)) {
        case H5T_INTEGER: name = (H5Tget_sign(t) == H5T_SGN_2 ? "int" : "uint") + std::to_string(bits); break;
        case H5T_FLOAT: name = "float" + std::to_string(bits) + (native_type(t) || bits == 16 ? "" : " (not IEEE)"); break;
        case H5T_STRING: return "string";
        case H5T_COMPOUND: return "compound";
        case H5T_OPAQUE: return "opaque";
        case H5T_BITFIELD: return "bitfield";
        case H5T_REFERENCE: return "reference";
        case H5T_VLEN: return "variable-length";
        case H5T_ARRAY: return "array";
        case H5T_ENUM: {  // h5py stores numpy's bool as an enum of FALSE and TRUE
            bool is_bool = H5Tget_nmembers(t) == 2;
            for (unsigned i = 0; is_bool && i < 2; ++i) {
                char* member = H5Tget_member_name(t, i);
                is_bool = member && std::string(member) == (i ? "TRUE" : "FALSE");
                H5free_memory(member);
            }
            return is_bool ? "bool" : "enum";
        }
        default: return "unknown type";
    }
    if (bits > 8 && H5Tget_order(t) == H5T_ORDER_BE) name += " (big-endian)";
    return name;
}

// "(16, 32, 48)", numpy's shape.
std::string shape_text(const std::vector<hsize_t>& dims) {
    std::string out = "(";
    for (std::size_t i = 0; i < dims.size(); ++i) out += (i ? ", " : "") + std::to_string(dims[i]);
    return out + (dims.size() == 1 ? ",)" : ")");
}

std::vector<hsize_t> extent(hid_t dataset) {
    const Id space(H5Dget_space(dataset));
    const int rank = space.ok() && H5Sget_simple_extent_type(space.get()) == H5S_SIMPLE ? H5Sget_simple_extent_ndims(space.get()) : 0;
    std::vector<hsize_t> dims(static_cast<std::size_t>(std::max(rank, 0)));
    if (rank > 0 && H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr) != rank) dims.clear();
    return dims;
}

struct Listed {
    std::string path;  // "/group/data"
    std::vector<hsize_t> dims;
    std::string type;
    std::string line() const { return path + " " + shape_text(dims) + " " + type; }
};

// Every dataset of the file reached by hard links (each once: libhdf5's
// visit skips objects it has seen), in name order.
std::vector<Listed> list_datasets(hid_t file, bool& truncated) {
    struct State {
        std::vector<Listed> found;
        bool truncated = false;
    } state;
    H5Lvisit(file, H5_INDEX_NAME, H5_ITER_INC, [](hid_t group, const char* name, const H5L_info_t* info, void* data) -> herr_t {
        auto* s = static_cast<State*>(data);
        if (info->type != H5L_TYPE_HARD) return 0;  // soft links repeat a hard one; external ones lead elsewhere
        const Id object(H5Oopen(group, name, H5P_DEFAULT));
        if (!object.ok() || H5Iget_type(object.get()) != H5I_DATASET) return 0;
        if (s->found.size() == kMaxListed) {
            s->truncated = true;
            return 1;  // stop
        }
        const Id type(H5Dget_type(object.get()));
        std::string path = "/";  // (appended: GCC 12's -Wrestrict misreads "/" + std::string)
        path += name;
        s->found.push_back({std::move(path), extent(object.get()), type.ok() ? type_name(type.get()) : "unknown type"});
        return 0;
    }, &state);
    H5Eclear2(H5E_DEFAULT);  // (a broken link on the way: what was listed stands)
    truncated = state.truncated;
    return std::move(state.found);
}

std::vector<std::string> detail_lines(const std::vector<Listed>& datasets, bool truncated) {
    std::vector<std::string> out;
    for (const Listed& d : datasets) out.push_back(d.line());
    if (truncated) out.push_back("(more datasets not listed)");
    return out;
}

// "/a (16, 32, 48) uint8, /b (4, 4, 4) float32, ...": for a one-line message.
std::string named(const std::vector<Listed>& datasets) {
    std::string out;
    for (std::size_t i = 0; i < datasets.size() && i < kMaxNamed; ++i) out += (i ? ", " : "") + datasets[i].line();
    if (datasets.size() > kMaxNamed) out += ", ... (kdskip info FILE lists them all)";
    return out.empty() ? "none" : out;
}

// The dataset's dimension labels (h5py: dset.dims[i].label, stored by
// H5DSset_label as the attribute DIMENSION_LABELS), "" where a dimension
// has none; empty if the dataset has no labels.
std::vector<std::string> dimension_labels(hid_t dataset, std::size_t rank, const std::string& where) {
    if (H5Aexists(dataset, "DIMENSION_LABELS") <= 0) return {};
    const Id attr(H5Aopen(dataset, "DIMENSION_LABELS", H5P_DEFAULT));
    const Id type(H5Aget_type(attr.get()));
    const Id space(H5Aget_space(attr.get()));
    if (!attr.ok() || !type.ok() || !space.ok() || H5Tget_class(type.get()) != H5T_STRING ||
        H5Sget_simple_extent_npoints(space.get()) != static_cast<hssize_t>(rank))
        fail(where, "the DIMENSION_LABELS attribute is not " + std::to_string(rank) + " strings (one per dimension)");
    std::vector<std::string> labels(rank);
    const Id memory(H5Tcopy(H5T_C_S1));
    if (H5Tis_variable_str(type.get()) > 0) {
        std::vector<char*> text(rank, nullptr);
        H5Tset_size(memory.get(), H5T_VARIABLE);
        if (H5Aread(attr.get(), memory.get(), text.data()) < 0)
            fail(where, "cannot read the DIMENSION_LABELS attribute: " + library_error());
        for (std::size_t i = 0; i < rank; ++i) {
            if (text[i]) labels[i] = text[i];
            H5free_memory(text[i]);
        }
    } else {
        const std::size_t size = H5Tget_size(type.get());
        if (size == 0 || size > 256) fail(where, "the DIMENSION_LABELS attribute holds strings of " + std::to_string(size) + " bytes");
        std::vector<char> text(rank * size);
        H5Tset_size(memory.get(), size);
        if (H5Aread(attr.get(), memory.get(), text.data()) < 0)
            fail(where, "cannot read the DIMENSION_LABELS attribute: " + library_error());
        for (std::size_t i = 0; i < rank; ++i) {
            const char* s = text.data() + i * size;
            labels[i].assign(s, std::find(s, s + size, '\0'));
        }
    }
    return labels;
}

std::optional<AxisKind> axis_kind(const std::string& label) {
    const std::string l = ascii_lower(label);
    if (l == "x") return AxisKind::X;
    if (l == "y") return AxisKind::Y;
    if (l == "z") return AxisKind::Z;
    if (l == "c" || l == "channel" || l == "channels") return AxisKind::Channel;
    if (l == "t" || l == "time") return AxisKind::Time;
    return std::nullopt;
}

// The kinds of the dataset's axes, slowest first: z, y, x for a 3-D one
// without labels; by its labels otherwise, which must name z, y and x in
// that order (x fastest: nothing to transpose), and a 4-/5-D dataset's
// other axes c and t.
std::vector<AxisKind> axis_kinds(hid_t dataset, std::size_t rank, const std::string& where) {
    if (rank < 3 || rank > 5)
        fail(where, std::to_string(rank) + "-D dataset: kdskip reads 3-D datasets (z, y, x), or 4-/5-D ones with "
                    "labelled t and c axes", ErrorCode::Unsupported);
    const std::vector<std::string> labels = dimension_labels(dataset, rank, where);
    const bool unlabelled = std::all_of(labels.begin(), labels.end(), [](const std::string& l) { return l.empty(); });
    if (unlabelled && rank == 3) return {AxisKind::Z, AxisKind::Y, AxisKind::X};
    if (unlabelled)
        fail(where, std::to_string(rank) + "-D dataset without dimension labels: label its axes (h5py: "
                    "dset.dims[0].label = 't'; t, c, z, y, x), kdskip does not guess them", ErrorCode::Unsupported);
    std::vector<AxisKind> kinds;
    std::string text;  // "t, z, y, x"
    for (std::size_t i = 0; i < rank; ++i) {
        const auto kind = axis_kind(labels[i]);
        if (!kind)
            fail(where, "dimension " + std::to_string(i) + " has the label " + quote(labels[i]) +
                            " (kdskip knows t or time, c or channel, z, y, x)", ErrorCode::Unsupported);
        if (std::count(kinds.begin(), kinds.end(), *kind))
            fail(where, "two dimensions are labelled " + std::string(axis_name(*kind)));
        kinds.push_back(*kind);
        text += (i ? ", " : "") + std::string(axis_name(*kind));
    }
    const auto at = [&](AxisKind k) { return std::find(kinds.begin(), kinds.end(), k) - kinds.begin(); };
    if (at(AxisKind::Z) == std::ptrdiff_t(rank) || at(AxisKind::Y) == std::ptrdiff_t(rank) || at(AxisKind::X) == std::ptrdiff_t(rank))
        fail(where, "dimension labels " + text + " do not name z, y and x", ErrorCode::Unsupported);
    if (!(at(AxisKind::Z) < at(AxisKind::Y) && at(AxisKind::Y) < at(AxisKind::X)))
        fail(where, "dimension labels " + text + ": kdskip reads z, y, x in that order (x fastest); transpose "
                    "the dataset", ErrorCode::Unsupported);
    return kinds;
}

// The voxel spacing (x, y, z) of the attribute element_size_um (z, y, x,
// or one value per dimension), else 1, 1, 1.
std::array<double, 3> dataset_spacing(hid_t dataset, const std::vector<AxisKind>& kinds, const std::string& where) {
    std::array<double, 3> spacing{1.0, 1.0, 1.0};
    if (H5Aexists(dataset, "element_size_um") <= 0) return spacing;
    const Id attr(H5Aopen(dataset, "element_size_um", H5P_DEFAULT));
    const Id type(H5Aget_type(attr.get()));
    const Id space(H5Aget_space(attr.get()));
    const hssize_t n = space.ok() ? H5Sget_simple_extent_npoints(space.get()) : -1;
    const H5T_class_t c = type.ok() ? H5Tget_class(type.get()) : H5T_NO_CLASS;
    if ((c != H5T_INTEGER && c != H5T_FLOAT) || (n != 3 && n != static_cast<hssize_t>(kinds.size())))
        fail(where, "the element_size_um attribute is not 3 numbers (z, y, x)");
    std::vector<double> v(static_cast<std::size_t>(n));
    if (H5Aread(attr.get(), H5T_NATIVE_DOUBLE, v.data()) < 0)
        fail(where, "cannot read the element_size_um attribute: " + library_error());
    for (std::size_t i = 0; i < v.size(); ++i) {
        const AxisKind k = n == 3 ? std::array{AxisKind::Z, AxisKind::Y, AxisKind::X}[i] : kinds[i];
        if (k == AxisKind::X) spacing[0] = v[i];
        if (k == AxisKind::Y) spacing[1] = v[i];
        if (k == AxisKind::Z) spacing[2] = v[i];
    }
    if (const auto why = spacing_problem(spacing)) fail(where, "element_size_um: " + *why);
    return spacing;
}

// What decoding the dataset takes: every filter must be one the library
// can decode (not a plugin it lacks: h5py's lzf, blosc); the result is at
// most how much one stored byte becomes (check_declared).
std::uint64_t check_filters(hid_t dcpl, const std::string& where) {
    const int n = H5Pget_nfilters(dcpl);
    std::uint64_t expansion = kPlainExpansion;
    for (int i = 0; i < n; ++i) {
        unsigned flags = 0, config = 0;
        std::size_t values = 0;
        char name[64] = {};
        const H5Z_filter_t id = H5Pget_filter2(dcpl, static_cast<unsigned>(i), &flags, &values, nullptr, sizeof name, name, &config);
        unsigned info = 0;
        if (id < 0 || H5Zfilter_avail(id) <= 0 || H5Zget_filter_info(id, &info) < 0 || !(info & H5Z_FILTER_CONFIG_DECODE_ENABLED)) {
            H5Eclear2(H5E_DEFAULT);
            const std::string label = name[0] ? quote(std::string_view(name, strnlen(name, sizeof name))) + " " : std::string();
            fail(where, "compressed with the HDF5 filter " + label + "(id " + std::to_string(id) +
                            "), which kdskip's libhdf5 cannot decode (a plugin filter: h5py's lzf, blosc, ...): rewrite it with "
                            "gzip (h5py: compression='gzip')", ErrorCode::Unsupported);
        }
        if (id == H5Z_FILTER_DEFLATE) expansion = expansion == kUnboundedExpansion ? expansion : kDeflateExpansion;
        else if (id != H5Z_FILTER_SHUFFLE && id != H5Z_FILTER_FLETCHER32) expansion = kUnboundedExpansion;
    }
    return expansion;
}

Volume read_dataset(hid_t file, const std::string& path, const std::string& where, const LoadOptions& options,
                    std::vector<std::string> details) {
    // External links lead to other files: not followed (a dataset access
    // list is a link access list too).
    const Id dapl(H5Pcreate(H5P_DATASET_ACCESS));
    H5Pset_elink_cb(dapl.get(), [](const char*, const char*, const char*, const char*, unsigned*, hid_t, void*) -> herr_t { return -1; }, nullptr);
    const Id dataset(H5Dopen2(file, path.c_str(), dapl.get()));
    if (!dataset.ok()) return Volume();  // the caller tells what the file holds instead
    const Id type(H5Dget_type(dataset.get()));
    const Id dcpl(H5Dget_create_plist(dataset.get()));
    if (!type.ok() || !dcpl.ok()) fail(where, "cannot read the dataset's header: " + library_error());
    const std::vector<hsize_t> shape = extent(dataset.get());
    const std::vector<AxisKind> kinds = axis_kinds(dataset.get(), shape.size(), where);
    const auto native = native_type(type.get());
    if (!native)
        fail(where, "unsupported HDF5 type " + type_name(type.get()) +
                        " (supported: uint8, int8, uint16, int16, int32, float32, float64)", ErrorCode::Unsupported);
    const H5D_layout_t layout = H5Pget_layout(dcpl.get());
    if (layout == H5D_VIRTUAL || H5Pget_external_count(dcpl.get()) > 0)
        fail(where, std::string("a ") + (layout == H5D_VIRTUAL ? "virtual dataset" : "dataset stored in external files") +
                        " is not supported (its data lie in other files)", ErrorCode::Unsupported);
    const std::uint64_t expansion = check_filters(dcpl.get(), where);

    VolumeFileInfo info{.format = "HDF5", .axes = {}, .type = native->type, .spacing = dataset_spacing(dataset.get(), kinds, where),
                        .details = std::move(details)};
    Dims dims{1, 1, 1};
    for (std::size_t i = 0; i < shape.size(); ++i) {
        const auto size = static_cast<std::int64_t>(std::min<hsize_t>(shape[i], hsize_t(INT64_MAX)));
        info.axes.push_back({kinds[i], size});
        if (kinds[i] == AxisKind::X) dims[0] = size;
        if (kinds[i] == AxisKind::Y) dims[1] = size;
        if (kinds[i] == AxisKind::Z) dims[2] = size;
    }
    const Plane plane = pick_plane(where, info, options);
    const std::size_t size = voxel_bytes(dims, native->type, where);
    const std::string what = describe(dims, native->type);

    // The library decodes a chunk at a time into a buffer of its own.
    std::uint64_t chunk_bytes = 0;
    if (layout == H5D_CHUNKED) {
        std::vector<hsize_t> chunk(shape.size());
        if (H5Pget_chunk(dcpl.get(), static_cast<int>(chunk.size()), chunk.data()) != static_cast<int>(chunk.size()))
            fail(where, "cannot read the dataset's chunk shape: " + library_error());
        chunk_bytes = H5Tget_size(type.get());
        for (hsize_t c : chunk) chunk_bytes = checked_product(chunk_bytes, c, where, "the chunk size");
    }
    check_memory(checked_sum(size, chunk_bytes, where, "the plane and a chunk"), options, where,
                 chunk_bytes ? what + " with a " + format_bytes(chunk_bytes) + " chunk buffer" : what);
    check_declared(size, H5Dget_storage_size(dataset.get()), expansion, options, where, what);

    // Only the plane picked: the channel and time step, every z, y, x.
    const Id file_space(H5Dget_space(dataset.get()));
    std::vector<hsize_t> start(shape.size(), 0), count(shape);
    for (std::size_t i = 0; i < shape.size(); ++i)
        if (kinds[i] == AxisKind::Channel || kinds[i] == AxisKind::Time) {
            start[i] = static_cast<hsize_t>(kinds[i] == AxisKind::Channel ? plane.channel : plane.time);
            count[i] = 1;
        }
    const hsize_t voxels = static_cast<hsize_t>(size / scalar_size(native->type));
    const Id memory_space(H5Screate_simple(1, &voxels, nullptr));
    if (!file_space.ok() || !memory_space.ok() ||
        H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr) < 0)
        fail(where, "cannot select the plane to read: " + library_error());
    std::shared_ptr<std::byte> data = allocate_voxels(size, where);
    if (H5Dread(dataset.get(), native->memory, memory_space.get(), file_space.get(), H5P_DEFAULT, data.get()) < 0)
        fail(where, "cannot read the data: " + library_error());
    return Volume::adopt(dims, native->type, std::move(data), info.spacing);
}

}  // namespace

Volume load_hdf5(const fs::path& file, const std::string& dataset, const LoadOptions& options) {
    const std::string where = file.string();
    checked_file_size(file, where);
    const std::lock_guard lock(library_mutex());
    const QuietErrors quiet;
    const Id fapl(H5Pcreate(H5P_FILE_ACCESS));
    H5Pset_fclose_degree(fapl.get(), H5F_CLOSE_STRONG);  // closing the file closes all that is open in it
    const Id h5(H5Fopen(file.c_str(), H5F_ACC_RDONLY, fapl.get()));
    if (!h5.ok()) fail(where, "not a readable HDF5 file: " + library_error());

    bool truncated = false;
    const std::vector<Listed> all = list_datasets(h5.get(), truncated);
    std::vector<Listed> volumes;  // the datasets of 3 or more dimensions
    for (const Listed& d : all)
        if (d.dims.size() >= 3) volumes.push_back(d);
    std::string path = dataset;
    if (path.empty() || path == "/") {
        if (volumes.size() != 1) {
            // What the file holds, for kdskip info; then the refusal.
            pick_plane(where, VolumeFileInfo{.format = "HDF5", .axes = {}, .details = detail_lines(all, truncated)}, options);
            if (volumes.empty())
                fail(where, "holds no dataset of 3 or more dimensions (datasets: " + named(all) + ")", ErrorCode::Unsupported);
            fail(where, "holds " + std::to_string(volumes.size()) + (truncated ? " or more" : "") +
                            " datasets: name one as " + where + ":/path (" + named(volumes) + ")", ErrorCode::Argument);
        }
        path = volumes[0].path;
    }
    const std::string dataset_where = where + ":" + (path.starts_with("/") ? "" : "/") + path;
    Volume v = read_dataset(h5.get(), path, dataset_where, options, detail_lines(all, truncated));
    if (v.empty()) {
        H5Eclear2(H5E_DEFAULT);
        const bool group = H5Lexists(h5.get(), path.c_str(), H5P_DEFAULT) > 0;
        H5Eclear2(H5E_DEFAULT);
        fail(dataset_where, std::string(group ? "is not a dataset (a group or a link elsewhere?)" : "no such dataset") +
                                "; the file's datasets: " + named(all), ErrorCode::NotFound);
    }
    return v;
}

}  // namespace kdskip::io_detail
