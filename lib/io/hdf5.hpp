#pragma once
// A small RAII layer over the HDF5 1.10 C API, enough for the state files (docs/architecture.md, "State
// file format"). Handles close themselves; HDF5's own error printing is switched off and every
// failure becomes an InputError with one line naming the file, the object and HDF5's reason.
//
// Element types are double, uint64_t, int32_t and uint8_t, stored little-endian. Reading converts
// whatever numeric type the file holds (HDF5 does the conversion), so a file written by another
// program with int64 ids or float32 positions still reads. Matrices are row-major: element (r, c)
// is data[r * cols + c], matching HDF5's C order, so (N, 2) holds one (x, y) pair per row.
#include <hdf5.h>

#include <concepts>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace mhslide::h5 {

// Owns one HDF5 identifier and releases it with the matching H5?close function.
class Handle {
 public:
  using Closer = herr_t (*)(hid_t);
  Handle() = default;
  Handle(hid_t id, Closer close) : id_(id), close_(close) {}
  Handle(Handle&& o) noexcept : id_(std::exchange(o.id_, H5I_INVALID_HID)), close_(o.close_) {}
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = std::exchange(o.id_, H5I_INVALID_HID);
      close_ = o.close_;
    }
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  ~Handle() { reset(); }

  hid_t get() const { return id_; }
  operator hid_t() const { return id_; }  // so a handle passes straight to the C API
  bool valid() const { return id_ >= 0; }
  // Closes now, ignoring errors (destructor path).
  void reset() noexcept;
  // Closes now and throws InputError if HDF5 reports a failure (for a file, a failed flush):
  // use it at the end of a write so a half-written file is never mistaken for a good one.
  void close();

 private:
  hid_t id_ = H5I_INVALID_HID;
  Closer close_ = nullptr;
};

template <class T>
concept Element =
    std::same_as<T, double> || std::same_as<T, uint64_t> || std::same_as<T, int32_t> || std::same_as<T, uint8_t>;

// A row-major matrix read from a 2D dataset.
template <Element T>
struct Matrix {
  std::size_t rows = 0, cols = 0;
  std::vector<T> data;
  T operator()(std::size_t r, std::size_t c) const { return data[r * cols + c]; }
};

// Switches HDF5's automatic error printing off (idempotent; every opener calls it).
void silence_errors();

// Files. create_file truncates an existing file.
Handle create_file(const std::string& path);
Handle open_file(const std::string& path, bool writable = false);

// Groups. create_group makes missing parents and opens the group if it already exists.
Handle create_group(hid_t loc, const std::string& path);
Handle open_group(hid_t loc, const std::string& path);
// Any object (group or dataset), e.g. to put attributes on it.
Handle open_object(hid_t loc, const std::string& path);

// True if every component of path exists below loc (absolute paths start at the root); never
// throws and never leaves an error on the HDF5 stack.
bool exists(hid_t loc, const std::string& path);
bool has_attribute(hid_t obj, const std::string& name);
// Names of the links directly in the group at path, in ascending name order.
std::vector<std::string> child_names(hid_t loc, const std::string& path);
// The dataset's dimensions (empty for a scalar dataset).
std::vector<hsize_t> shape(hid_t loc, const std::string& path);

// Datasets; write_* creates missing parent groups and fails if the dataset exists.
template <Element T>
void write_1d(hid_t loc, const std::string& path, const std::vector<T>& data);
template <Element T>
void write_2d(hid_t loc, const std::string& path, const std::vector<T>& data, std::size_t cols);
// read_1d requires rank 1; read_2d requires rank 2.
template <Element T>
std::vector<T> read_1d(hid_t loc, const std::string& path);
template <Element T>
Matrix<T> read_2d(hid_t loc, const std::string& path);
// 1D datasets of variable-length UTF-8 strings (reading also accepts fixed-length strings).
void write_strings(hid_t loc, const std::string& path, const std::vector<std::string>& data);
std::vector<std::string> read_strings(hid_t loc, const std::string& path);

// Scalar attributes on an object (a file id means the root group). Integers are stored as int64
// (signed) or uint64 (unsigned); strings as variable-length UTF-8.
void write_attribute(hid_t obj, const std::string& name, double value);
void write_attribute(hid_t obj, const std::string& name, const std::string& value);
inline void write_attribute(hid_t obj, const std::string& name, const char* value) {
  write_attribute(obj, name, std::string(value));
}
void write_int_attribute(hid_t obj, const std::string& name, int64_t value);
void write_uint_attribute(hid_t obj, const std::string& name, uint64_t value);
template <std::signed_integral T>
void write_attribute(hid_t obj, const std::string& name, T value) {
  write_int_attribute(obj, name, static_cast<int64_t>(value));
}
template <std::unsigned_integral T>
requires(!std::same_as<T, bool>) void write_attribute(hid_t obj, const std::string& name, T value) {
  write_uint_attribute(obj, name, static_cast<uint64_t>(value));
}

// Reading accepts a scalar or a one-element array of any numeric type (strings: fixed-length or
// variable-length, trailing NUL or space padding removed).
double read_double_attribute(hid_t obj, const std::string& name);
int64_t read_int_attribute(hid_t obj, const std::string& name);
uint64_t read_uint_attribute(hid_t obj, const std::string& name);
std::string read_string_attribute(hid_t obj, const std::string& name);

// For messages: the name of the file loc belongs to, and the absolute path of path below loc.
std::string file_name(hid_t loc);
std::string object_path(hid_t loc, const std::string& path);

}  // namespace mhslide::h5
