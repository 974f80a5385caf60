#include "io/hdf5.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>

#include "core/error.hpp"

namespace mhslide::h5 {

namespace {

// HDF5 clears its error stack at the start of every API call, so the reason must be taken before
// any other call (including the ones that build the message).
std::string take_reason() {
  std::string reason;
  H5Ewalk2(
      H5E_DEFAULT, H5E_WALK_DOWNWARD,
      [](unsigned, const H5E_error2_t* e, void* data) -> herr_t {
        // The innermost entry is the most specific ("object 'x' doesn't exist").
        if (e && e->desc && *e->desc) *static_cast<std::string*>(data) = e->desc;
        return 0;
      },
      &reason);
  H5Eclear2(H5E_DEFAULT);
  std::replace(reason.begin(), reason.end(), '\n', ' ');
  if (reason.size() > 200) reason = reason.substr(0, 200) + "...";
  return reason.empty() ? std::string("HDF5 reported an error") : reason;
}

[[noreturn]] void fail(hid_t loc, const std::string& path, const std::string& what) {
  const std::string reason = take_reason();
  throw InputError(file_name(loc) + ": cannot " + what + " " + object_path(loc, path) + " (" + reason + ")");
}

[[noreturn]] void fail_file(const std::string& path, const std::string& what) {
  const std::string reason = take_reason();
  throw InputError("cannot " + what + " " + path + " (" + reason + ")");
}

std::string attribute_label(hid_t obj, const std::string& name) {
  const std::string where = object_path(obj, "");
  return where == "/" ? "root attribute '" + name + "'" : "attribute '" + name + "' of " + where;
}

[[noreturn]] void fail_attribute(hid_t obj, const std::string& name, const std::string& what) {
  const std::string reason = take_reason();
  throw InputError(file_name(obj) + ": cannot " + what + " " + attribute_label(obj, name) + " (" + reason + ")");
}

template <class T>
struct Types;
template <>
struct Types<double> {
  static hid_t mem() { return H5T_NATIVE_DOUBLE; }
  static hid_t file() { return H5T_IEEE_F64LE; }
};
template <>
struct Types<uint64_t> {
  static hid_t mem() { return H5T_NATIVE_UINT64; }
  static hid_t file() { return H5T_STD_U64LE; }
};
template <>
struct Types<int32_t> {
  static hid_t mem() { return H5T_NATIVE_INT32; }
  static hid_t file() { return H5T_STD_I32LE; }
};
template <>
struct Types<uint8_t> {
  static hid_t mem() { return H5T_NATIVE_UINT8; }
  static hid_t file() { return H5T_STD_U8LE; }
};

// Link creation that makes missing parent groups, with UTF-8 names.
Handle parents_lcpl() {
  Handle p(H5Pcreate(H5P_LINK_CREATE), H5Pclose);
  H5Pset_create_intermediate_group(p, 1);
  H5Pset_char_encoding(p, H5T_CSET_UTF8);
  return p;
}

Handle vlen_utf8_type() {
  Handle t(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(t, H5T_VARIABLE);
  H5Tset_cset(t, H5T_CSET_UTF8);
  return t;
}

template <Element T>
void write_nd(hid_t loc, const std::string& path, const T* data, const std::vector<hsize_t>& dims) {
  Handle space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose);
  if (!space.valid()) fail(loc, path, "create the dataspace of");
  Handle lcpl = parents_lcpl();
  Handle dset(H5Dcreate2(loc, path.c_str(), Types<T>::file(), space, lcpl, H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
  if (!dset.valid()) fail(loc, path, "create dataset");
  hsize_t count = 1;
  for (auto d : dims) count *= d;
  // Nothing to transfer for an empty dataset (HDF5 refuses a null buffer).
  if (count > 0 && H5Dwrite(dset, Types<T>::mem(), H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)
    fail(loc, path, "write dataset");
}

template <Element T>
std::vector<T> read_nd(hid_t loc, const std::string& path, std::vector<hsize_t>& dims) {
  Handle dset(H5Dopen2(loc, path.c_str(), H5P_DEFAULT), H5Dclose);
  if (!dset.valid()) fail(loc, path, "open dataset");
  Handle space(H5Dget_space(dset), H5Sclose);
  Handle type(H5Dget_type(dset), H5Tclose);
  if (!space.valid() || !type.valid()) fail(loc, path, "inspect dataset");
  const H5T_class_t cls = H5Tget_class(type);
  if (cls != H5T_INTEGER && cls != H5T_FLOAT)
    throw InputError(file_name(loc) + ": dataset " + object_path(loc, path) + " is not numeric");
  const int rank = H5Sget_simple_extent_ndims(space);
  dims.assign(static_cast<std::size_t>(std::max(rank, 0)), 0);
  if (rank > 0) H5Sget_simple_extent_dims(space, dims.data(), nullptr);
  const hssize_t n = H5Sget_simple_extent_npoints(space);
  // No dataset of a state file comes near 2^28 values (the paper case holds about 1e6 in its
  // largest); a damaged header claiming 2^31 would otherwise end in std::bad_alloc (exit 1).
  constexpr hssize_t kMaxValues = hssize_t{1} << 28;
  if (n > kMaxValues)
    throw InputError(file_name(loc) + ": dataset " + object_path(loc, path) + " claims " + std::to_string(n) +
                     " values, more than any state holds (2^28): the file is damaged");
  std::vector<T> out(static_cast<std::size_t>(std::max<hssize_t>(n, 0)));
  if (!out.empty() && H5Dread(dset, Types<T>::mem(), H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0)
    fail(loc, path, "read dataset");
  return out;
}

std::string shape_text(const std::vector<hsize_t>& dims) {
  std::string s = "(";
  for (std::size_t k = 0; k < dims.size(); ++k) s += (k ? ", " : "") + std::to_string(dims[k]);
  return s + ")";
}

// Decodes n string items of a string type (variable- or fixed-length) through `read`, which
// transfers them into a buffer with the given memory type and throws on failure.
template <class Read>
std::vector<std::string> decode_strings(hid_t type, hid_t space, std::size_t n, Read read) {
  std::vector<std::string> out(n);
  if (n == 0) return out;
  // The memory type is a copy of the file type: HDF5 does not convert between ASCII and UTF-8.
  Handle mem(H5Tcopy(type), H5Tclose);
  if (H5Tis_variable_str(type) > 0) {
    std::vector<char*> buf(n, nullptr);
    read(mem.get(), static_cast<void*>(buf.data()));
    for (std::size_t k = 0; k < n; ++k) out[k] = buf[k] ? buf[k] : "";
    H5Dvlen_reclaim(mem, space, H5P_DEFAULT, buf.data());
  } else {
    const std::size_t size = H5Tget_size(type);
    const bool space_padded = H5Tget_strpad(type) == H5T_STR_SPACEPAD;
    std::vector<char> buf(n * size + 1, '\0');
    read(mem.get(), static_cast<void*>(buf.data()));
    for (std::size_t k = 0; k < n; ++k) {
      std::string s(buf.data() + k * size, size);
      s = s.substr(0, s.find('\0'));
      if (space_padded) s.erase(s.find_last_not_of(' ') + 1);
      out[k] = s;
    }
  }
  return out;
}

// An attribute holding exactly one value (scalar or one-element array), with its space and type.
struct SingleAttribute {
  Handle attr, space, type;
};

SingleAttribute open_single_attribute(hid_t obj, const std::string& name) {
  SingleAttribute s;
  s.attr = Handle(H5Aopen(obj, name.c_str(), H5P_DEFAULT), H5Aclose);
  if (!s.attr.valid()) fail_attribute(obj, name, "open");
  s.space = Handle(H5Aget_space(s.attr), H5Sclose);
  s.type = Handle(H5Aget_type(s.attr), H5Tclose);
  if (!s.space.valid() || !s.type.valid()) fail_attribute(obj, name, "inspect");
  const hssize_t n = H5Sget_simple_extent_npoints(s.space);
  if (n != 1)
    throw InputError(file_name(obj) + ": " + attribute_label(obj, name) + " has " + std::to_string(n) +
                     " elements; expected a single value");
  return s;
}

template <class T>
T read_number_attribute(hid_t obj, const std::string& name, hid_t mem) {
  const SingleAttribute a = open_single_attribute(obj, name);
  const H5T_class_t cls = H5Tget_class(a.type);
  if (cls != H5T_INTEGER && cls != H5T_FLOAT)
    throw InputError(file_name(obj) + ": " + attribute_label(obj, name) + " is not a number");
  if constexpr (std::is_integral_v<T>) {
    // A float stored where a count or version is wanted: HDF5 would truncate 1.5 to 1 (and a NaN
    // to anything); only a whole number in the type's range is taken.
    if (cls == H5T_FLOAT) {
      double d = 0;
      if (H5Aread(a.attr, H5T_NATIVE_DOUBLE, &d) < 0) fail_attribute(obj, name, "read");
      const bool fits = d >= static_cast<double>(std::numeric_limits<T>::lowest()) &&
                        d < static_cast<double>(std::numeric_limits<T>::max());
      if (!(std::isfinite(d) && d == std::floor(d) && fits))
        throw InputError(file_name(obj) + ": " + attribute_label(obj, name) + " is " + std::to_string(d) +
                         ", not a whole number");
      return static_cast<T>(d);
    }
  }
  T v{};
  if (H5Aread(a.attr, mem, &v) < 0) fail_attribute(obj, name, "read");
  return v;
}

void write_scalar_attribute(hid_t obj, const std::string& name, hid_t file_type, hid_t mem_type, const void* v) {
  // Overwrite semantics: an existing attribute of that name is replaced.
  if (H5Aexists(obj, name.c_str()) > 0 && H5Adelete(obj, name.c_str()) < 0) fail_attribute(obj, name, "replace");
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle a(H5Acreate2(obj, name.c_str(), file_type, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  if (!a.valid()) fail_attribute(obj, name, "create");
  if (H5Awrite(a, mem_type, v) < 0) fail_attribute(obj, name, "write");
}

}  // namespace

void Handle::reset() noexcept {
  if (id_ >= 0 && close_) close_(id_);
  id_ = H5I_INVALID_HID;
}

void Handle::close() {
  if (!valid()) return;
  const std::string file = file_name(id_);
  const herr_t rc = close_ ? close_(id_) : 0;
  id_ = H5I_INVALID_HID;
  if (rc < 0) {
    const std::string reason = take_reason();
    throw InputError(file + ": cannot finish writing (" + reason + ")");
  }
}

void silence_errors() {
  // Per call rather than once: in a thread-safe HDF5 build the setting is per thread.
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
}

std::string file_name(hid_t loc) {
  const ssize_t n = H5Fget_name(loc, nullptr, 0);
  if (n <= 0) {
    H5Eclear2(H5E_DEFAULT);
    return "<unknown file>";
  }
  std::string s(static_cast<std::size_t>(n) + 1, '\0');
  H5Fget_name(loc, s.data(), s.size());
  s.resize(static_cast<std::size_t>(n));
  return s;
}

std::string object_path(hid_t loc, const std::string& path) {
  if (!path.empty() && path[0] == '/') return path;
  std::string base = "/";
  const ssize_t n = H5Iget_name(loc, nullptr, 0);
  if (n > 0) {
    base.assign(static_cast<std::size_t>(n) + 1, '\0');
    H5Iget_name(loc, base.data(), base.size());
    base.resize(static_cast<std::size_t>(n));
  } else {
    H5Eclear2(H5E_DEFAULT);
  }
  if (path.empty()) return base;
  return base.back() == '/' ? base + path : base + "/" + path;
}

Handle create_file(const std::string& path) {
  silence_errors();
  // Strong close degree: closing the file closes anything a caller left open, so the data is on
  // disk when create_file's handle is closed (the atomic rename relies on it).
  Handle fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
  H5Pset_fclose_degree(fapl, H5F_CLOSE_STRONG);
  Handle f(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl), H5Fclose);
  if (!f.valid()) fail_file(path, "create");
  return f;
}

Handle open_file(const std::string& path, bool writable) {
  silence_errors();
  Handle f(H5Fopen(path.c_str(), writable ? H5F_ACC_RDWR : H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!f.valid()) fail_file(path, "open");
  return f;
}

Handle create_group(hid_t loc, const std::string& path) {
  if (exists(loc, path)) return open_group(loc, path);
  Handle lcpl = parents_lcpl();
  Handle g(H5Gcreate2(loc, path.c_str(), lcpl, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
  if (!g.valid()) fail(loc, path, "create group");
  return g;
}

Handle open_group(hid_t loc, const std::string& path) {
  Handle g(H5Gopen2(loc, path.c_str(), H5P_DEFAULT), H5Gclose);
  if (!g.valid()) fail(loc, path, "open group");
  return g;
}

Handle open_object(hid_t loc, const std::string& path) {
  Handle o(H5Oopen(loc, path.c_str(), H5P_DEFAULT), H5Oclose);
  if (!o.valid()) fail(loc, path, "open");
  return o;
}

bool exists(hid_t loc, const std::string& path) {
  silence_errors();
  if (H5Iis_valid(loc) <= 0) {
    H5Eclear2(H5E_DEFAULT);
    return false;
  }
  if (path.empty() || path == "/" || path == ".") return true;
  // H5Lexists fails rather than answering when a parent is missing, so walk the components.
  std::string prefix = path[0] == '/' ? "/" : "";
  std::size_t pos = path[0] == '/' ? 1 : 0;
  while (pos < path.size()) {
    std::size_t next = path.find('/', pos);
    if (next == std::string::npos) next = path.size();
    if (next > pos) {
      if (!prefix.empty() && prefix.back() != '/') prefix += '/';
      prefix += path.substr(pos, next - pos);
      if (H5Lexists(loc, prefix.c_str(), H5P_DEFAULT) <= 0) {
        H5Eclear2(H5E_DEFAULT);
        return false;
      }
    }
    pos = next + 1;
  }
  // A link may dangle (soft or external link to nothing).
  const htri_t ok = H5Oexists_by_name(loc, path.c_str(), H5P_DEFAULT);
  H5Eclear2(H5E_DEFAULT);
  return ok > 0;
}

bool has_attribute(hid_t obj, const std::string& name) {
  const htri_t e = H5Aexists(obj, name.c_str());
  H5Eclear2(H5E_DEFAULT);
  return e > 0;
}

std::vector<std::string> child_names(hid_t loc, const std::string& path) {
  Handle g = open_group(loc, path);
  std::vector<std::string> names;
  hsize_t idx = 0;
  const herr_t rc = H5Literate(
      g, H5_INDEX_NAME, H5_ITER_INC, &idx,
      [](hid_t, const char* name, const H5L_info_t*, void* data) -> herr_t {
        static_cast<std::vector<std::string>*>(data)->emplace_back(name);
        return 0;
      },
      &names);
  if (rc < 0) fail(loc, path, "list group");
  return names;
}

std::vector<hsize_t> shape(hid_t loc, const std::string& path) {
  Handle dset(H5Dopen2(loc, path.c_str(), H5P_DEFAULT), H5Dclose);
  if (!dset.valid()) fail(loc, path, "open dataset");
  Handle space(H5Dget_space(dset), H5Sclose);
  const int rank = H5Sget_simple_extent_ndims(space);
  if (rank < 0) fail(loc, path, "inspect dataset");
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  if (rank > 0) H5Sget_simple_extent_dims(space, dims.data(), nullptr);
  return dims;
}

template <Element T>
void write_1d(hid_t loc, const std::string& path, const std::vector<T>& data) {
  write_nd<T>(loc, path, data.data(), {static_cast<hsize_t>(data.size())});
}

template <Element T>
void write_2d(hid_t loc, const std::string& path, const std::vector<T>& data, std::size_t cols) {
  if (cols == 0 || data.size() % cols != 0)
    throw InputError(file_name(loc) + ": cannot write dataset " + object_path(loc, path) + ": " +
                     std::to_string(data.size()) + " values do not fill rows of " + std::to_string(cols));
  write_nd<T>(loc, path, data.data(), {static_cast<hsize_t>(data.size() / cols), static_cast<hsize_t>(cols)});
}

template <Element T>
std::vector<T> read_1d(hid_t loc, const std::string& path) {
  std::vector<hsize_t> dims;
  auto v = read_nd<T>(loc, path, dims);
  if (dims.size() != 1)
    throw InputError(file_name(loc) + ": dataset " + object_path(loc, path) + " has shape " + shape_text(dims) +
                     "; expected one dimension");
  return v;
}

template <Element T>
Matrix<T> read_2d(hid_t loc, const std::string& path) {
  std::vector<hsize_t> dims;
  Matrix<T> m;
  m.data = read_nd<T>(loc, path, dims);
  if (dims.size() != 2)
    throw InputError(file_name(loc) + ": dataset " + object_path(loc, path) + " has shape " + shape_text(dims) +
                     "; expected two dimensions");
  m.rows = static_cast<std::size_t>(dims[0]);
  m.cols = static_cast<std::size_t>(dims[1]);
  return m;
}

#define MHSLIDE_H5_INSTANTIATE(T)                                                           \
  template void write_1d<T>(hid_t, const std::string&, const std::vector<T>&);              \
  template void write_2d<T>(hid_t, const std::string&, const std::vector<T>&, std::size_t); \
  template std::vector<T> read_1d<T>(hid_t, const std::string&);                            \
  template Matrix<T> read_2d<T>(hid_t, const std::string&);
MHSLIDE_H5_INSTANTIATE(double)
MHSLIDE_H5_INSTANTIATE(uint64_t)
MHSLIDE_H5_INSTANTIATE(int32_t)
MHSLIDE_H5_INSTANTIATE(uint8_t)
#undef MHSLIDE_H5_INSTANTIATE

void write_strings(hid_t loc, const std::string& path, const std::vector<std::string>& data) {
  Handle type = vlen_utf8_type();
  const hsize_t n = data.size();
  Handle space(H5Screate_simple(1, &n, nullptr), H5Sclose);
  Handle lcpl = parents_lcpl();
  Handle dset(H5Dcreate2(loc, path.c_str(), type, space, lcpl, H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
  if (!dset.valid()) fail(loc, path, "create dataset");
  std::vector<const char*> ptrs;
  ptrs.reserve(data.size());
  for (const auto& s : data) ptrs.push_back(s.c_str());
  if (n > 0 && H5Dwrite(dset, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, ptrs.data()) < 0) fail(loc, path, "write dataset");
}

std::vector<std::string> read_strings(hid_t loc, const std::string& path) {
  Handle dset(H5Dopen2(loc, path.c_str(), H5P_DEFAULT), H5Dclose);
  if (!dset.valid()) fail(loc, path, "open dataset");
  Handle space(H5Dget_space(dset), H5Sclose);
  Handle type(H5Dget_type(dset), H5Tclose);
  if (H5Tget_class(type) != H5T_STRING)
    throw InputError(file_name(loc) + ": dataset " + object_path(loc, path) + " does not hold strings");
  if (H5Sget_simple_extent_ndims(space) != 1)
    throw InputError(file_name(loc) + ": dataset " + object_path(loc, path) + " is not one-dimensional");
  const auto n = static_cast<std::size_t>(H5Sget_simple_extent_npoints(space));
  return decode_strings(type, space, n, [&](hid_t mem, void* buf) {
    if (H5Dread(dset, mem, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf) < 0) fail(loc, path, "read dataset");
  });
}

void write_attribute(hid_t obj, const std::string& name, double value) {
  write_scalar_attribute(obj, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &value);
}

void write_int_attribute(hid_t obj, const std::string& name, int64_t value) {
  write_scalar_attribute(obj, name, H5T_STD_I64LE, H5T_NATIVE_INT64, &value);
}

void write_uint_attribute(hid_t obj, const std::string& name, uint64_t value) {
  write_scalar_attribute(obj, name, H5T_STD_U64LE, H5T_NATIVE_UINT64, &value);
}

void write_attribute(hid_t obj, const std::string& name, const std::string& value) {
  Handle type = vlen_utf8_type();
  const char* p = value.c_str();
  write_scalar_attribute(obj, name, type, type, &p);
}

double read_double_attribute(hid_t obj, const std::string& name) {
  return read_number_attribute<double>(obj, name, H5T_NATIVE_DOUBLE);
}

int64_t read_int_attribute(hid_t obj, const std::string& name) {
  return read_number_attribute<int64_t>(obj, name, H5T_NATIVE_INT64);
}

uint64_t read_uint_attribute(hid_t obj, const std::string& name) {
  return read_number_attribute<uint64_t>(obj, name, H5T_NATIVE_UINT64);
}

std::string read_string_attribute(hid_t obj, const std::string& name) {
  const SingleAttribute a = open_single_attribute(obj, name);
  if (H5Tget_class(a.type) != H5T_STRING)
    throw InputError(file_name(obj) + ": " + attribute_label(obj, name) + " is not a string");
  return decode_strings(a.type, a.space, 1, [&](hid_t mem, void* buf) {
    if (H5Aread(a.attr, mem, buf) < 0) fail_attribute(obj, name, "read");
  })[0];
}

}  // namespace mhslide::h5
