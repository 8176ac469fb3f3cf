#include "pcd_reader.hpp"

#include <array>
#include <charconv>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string_view>
#include <vector>

#include "mapfuse/core/error.hpp"

namespace mapfuse::io::detail {
namespace {

enum class Encoding { kAscii, kBinary, kCompressed };

struct Field {
  std::string name;
  unsigned size = 4;  // bytes of one value: 1, 2, 4 or 8
  char type = 'F';    // I, U or F
  std::uint64_t count = 1;
  std::uint64_t offset = 0;  // in a point, after the fields before it
};

struct Header {
  std::vector<Field> fields;
  std::uint64_t width = 0, height = 0, points = 0, point_step = 0;
  Encoding encoding = Encoding::kAscii;
  std::size_t data_offset = 0;  // first byte after the DATA line
  int lines = 0;                // header lines, for the line numbers of ASCII points
};

constexpr int kMaxHeaderLines = 1000;

std::vector<std::string_view> splitWords(std::string_view line) {
  std::vector<std::string_view> words;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    const std::size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
    if (i > start) words.push_back(line.substr(start, i - start));
  }
  return words;
}

class HeaderParser {
 public:
  HeaderParser(const std::string& bytes, const std::string& path) : bytes_(bytes), path_(path) {}

  Header parse() {
    std::size_t pos = 0;
    for (;;) {
      const auto line = nextLine(pos);
      const auto words = splitWords(line);
      if (words.empty() || words[0][0] == '#') continue;
      std::string key(words[0]);
      if (key == "COLUMNS") key = "FIELDS";  // the name before PCD v0.7
      const std::vector<std::string_view> values(words.begin() + 1, words.end());
      for (const auto& k : seen_)
        if (k == key) refuseLine("a second " + key + " line (each header line is given once)");
      seen_.push_back(key);
      if (key == "DATA") {
        readData(values);
        h_.data_offset = pos;
        break;
      }
      readLine(key, values);
    }
    h_.lines = line_;
    if (!seen_fields_) refuseHeader("no FIELDS line before DATA");
    // SIZE, TYPE and COUNT default to 4, F and 1, as in PCL; the combinations must exist.
    layOutFields();
    countPoints();
    return h_;
  }

 private:
  /// The header line at `pos` (without its line end), `pos` moved past it; refused when it is
  /// not ASCII text or when the file ends (or passes kMaxHeaderLines) before a DATA line.
  std::string_view nextLine(std::size_t& pos) {
    if (pos >= bytes_.size()) refuseHeader("no DATA line");
    if (line_ >= kMaxHeaderLines)
      refuseHeader("no DATA line in the first " + std::to_string(kMaxHeaderLines) + " lines");
    std::size_t end = bytes_.find('\n', pos);
    const std::size_t next = end == std::string::npos ? bytes_.size() : end + 1;
    if (end == std::string::npos) end = bytes_.size();
    std::string_view line(bytes_.data() + pos, end - pos);
    pos = next;
    ++line_;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    for (const char c : line)
      if ((static_cast<unsigned char>(c) < 0x20 && c != '\t') ||
          static_cast<unsigned char>(c) > 0x7e)
        refuseLine("not ASCII text");
    return line;
  }

  /// One header line before DATA.
  void readLine(const std::string& key, const std::vector<std::string_view>& values) {
    if (key == "VERSION") {
      return;
    } else if (key == "FIELDS") {
      readFields(values);
    } else if (key == "SIZE" || key == "TYPE" || key == "COUNT") {
      readFieldValues(key, values);
    } else if (key == "WIDTH" || key == "HEIGHT" || key == "POINTS") {
      if (values.size() != 1) refuseLine(key + " needs one value");
      const std::uint64_t v = number(values[0], key.c_str());
      if (key == "WIDTH") {
        h_.width = v;
        seen_width_ = true;
      } else if (key == "HEIGHT") {
        h_.height = v;
        seen_height_ = true;
      } else {
        h_.points = v;
        seen_points_ = true;
      }
    } else if (key == "VIEWPOINT") {
      if (values.size() != 7) refuseLine("VIEWPOINT needs 7 values (tx ty tz qw qx qy qz)");
    } else {
      refuseLine("unknown keyword '" + key + "'");
    }
  }

  void readFields(const std::vector<std::string_view>& values) {
    if (values.empty()) refuseLine("FIELDS without field names");
    for (const auto& v : values) {
      Field f;
      f.name = std::string(v);
      if (f.name != "_")
        for (const auto& other : h_.fields)
          if (other.name == f.name) refuseLine("field '" + f.name + "' is given twice");
      h_.fields.push_back(std::move(f));
    }
    seen_fields_ = true;
  }

  /// SIZE, TYPE or COUNT: one value per field.
  void readFieldValues(const std::string& key, const std::vector<std::string_view>& values) {
    if (!seen_fields_) refuseLine(key + " before FIELDS");
    if (values.size() != h_.fields.size())
      refuseLine(key + " has " + std::to_string(values.size()) + " values for " +
                 std::to_string(h_.fields.size()) + " fields");
    for (std::size_t i = 0; i < values.size(); ++i) {
      Field& f = h_.fields[i];
      const std::string v(values[i]);
      if (key == "SIZE") {
        if (v != "1" && v != "2" && v != "4" && v != "8")
          refuseLine("SIZE value '" + v + "' (a PCD field has 1, 2, 4 or 8 bytes)");
        f.size = static_cast<unsigned>(v[0] - '0');
      } else if (key == "TYPE") {
        if (v != "I" && v != "U" && v != "F" && v != "i" && v != "u" && v != "f")
          refuseLine("TYPE value '" + v + "' (a PCD field is of type I, U or F)");
        f.type = static_cast<char>(v[0] & ~0x20);
      } else {
        f.count = number(v, "COUNT");
        if (f.count == 0) refuseLine("COUNT value '0' (a field has at least one value)");
      }
    }
  }

  void readData(const std::vector<std::string_view>& values) {
    if (values.size() != 1) refuseLine("DATA needs one value");
    if (values[0] == "ascii")
      h_.encoding = Encoding::kAscii;
    else if (values[0] == "binary")
      h_.encoding = Encoding::kBinary;
    else if (values[0] == "binary_compressed")
      h_.encoding = Encoding::kCompressed;
    else
      refuseLine("DATA '" + std::string(values[0]) +
                 "' (expected ascii, binary or binary_compressed)");
  }

  /// Each field's offset in a point, and the point's size.
  void layOutFields() {
    std::uint64_t offset = 0;
    for (Field& f : h_.fields) {
      if (f.type == 'F' && f.size != 4 && f.size != 8)
        refuseHeader("field '" + f.name + "' is TYPE F of SIZE " + std::to_string(f.size) +
                     " (a float has 4 or 8 bytes)");
      f.offset = offset;
      offset += f.size * f.count;  // f.count < 10^9: no overflow with any number of fields
    }
    h_.point_step = offset;
  }

  /// Points: WIDTH x HEIGHT, which POINTS must equal; without WIDTH and HEIGHT (PCD v0.6)
  /// POINTS alone, one row.
  void countPoints() {
    if (!seen_width_ && !seen_height_) {
      if (!seen_points_) refuseHeader("no WIDTH, HEIGHT or POINTS line");
      h_.width = h_.points;
      h_.height = 1;
    } else {
      if (!seen_width_) refuseHeader("HEIGHT without WIDTH");
      if (!seen_height_) h_.height = 1;
      if (!seen_points_) h_.points = h_.width * h_.height;
      if (h_.width * h_.height != h_.points)  // each below 10^9: no overflow
        refuseHeader("WIDTH " + std::to_string(h_.width) + " x HEIGHT " +
                     std::to_string(h_.height) + " is not POINTS " + std::to_string(h_.points));
    }
  }

  [[noreturn]] void refuseHeader(const std::string& why) const {
    throw IoError("cannot read PCD '" + path_ + "': " + why);
  }
  [[noreturn]] void refuseLine(const std::string& why) const {
    refuseHeader("header line " + std::to_string(line_) + ": " + why);
  }
  std::uint64_t number(std::string_view token, const char* key) const {
    if (token.empty() || token.size() > 9 ||
        token.find_first_not_of("0123456789") != std::string_view::npos)
      refuseLine(std::string(key) + " value '" + std::string(token) + "' is not a count");
    std::uint64_t v = 0;
    for (const char c : token) v = v * 10 + static_cast<std::uint64_t>(c - '0');
    return v;
  }

  const std::string& bytes_;
  const std::string& path_;
  Header h_;
  int line_ = 0;
  std::vector<std::string> seen_;  // keys of the lines read, each allowed once
  bool seen_width_ = false, seen_height_ = false, seen_points_ = false, seen_fields_ = false;
};

/// LZF (liblzf's format, as PCL writes it) into exactly `out_len` bytes; false when the data is
/// corrupt: a run past either end, a back reference before the start, or a size mismatch.
bool lzfDecompress(const unsigned char* in, std::size_t in_len, unsigned char* out,
                   std::size_t out_len) {
  std::size_t ip = 0, op = 0;
  while (ip < in_len) {
    const unsigned ctrl = in[ip++];
    if (ctrl < 32) {  // a literal run of ctrl + 1 bytes
      const std::size_t len = ctrl + 1;
      if (in_len - ip < len || out_len - op < len) return false;
      std::memcpy(out + op, in + ip, len);
      ip += len;
      op += len;
    } else {  // a back reference: length (ctrl >> 5) + 2, distance from 13 bits + 1
      std::size_t len = ctrl >> 5;
      if (len == 7) {
        if (ip >= in_len) return false;
        len += in[ip++];
      }
      if (ip >= in_len) return false;
      const std::size_t back = ((std::size_t{ctrl} & 0x1f) << 8) + in[ip++] + 1;
      len += 2;
      if (back > op || out_len - op < len) return false;
      for (std::size_t k = 0; k < len; ++k) out[op + k] = out[op + k - back];  // may overlap
      op += len;
    }
  }
  return op == out_len;
}

/// One value of `size` bytes and `type` I/U/F as a double.
double valueAt(const unsigned char* p, char type, unsigned size) {
  const auto as = [p](auto v) {
    std::memcpy(&v, p, sizeof v);
    return static_cast<double>(v);
  };
  if (type == 'F') return size == 4 ? as(float{}) : as(double{});
  if (type == 'I') {
    switch (size) {
      case 1:
        return as(std::int8_t{});
      case 2:
        return as(std::int16_t{});
      case 4:
        return as(std::int32_t{});
      default:
        return as(std::int64_t{});
    }
  }
  switch (size) {
    case 1:
      return as(std::uint8_t{});
    case 2:
      return as(std::uint16_t{});
    case 4:
      return as(std::uint32_t{});
    default:
      return as(std::uint64_t{});
  }
}

/// Parses an ASCII value of a field into its binary form at `dst`; false when it is not a
/// number of that type (or out of its range).
bool parseValue(std::string_view token, char type, unsigned size, unsigned char* dst) {
  if (!token.empty() && token[0] == '+') token.remove_prefix(1);
  const char* first = token.data();
  const char* last = first + token.size();
  const auto store = [dst](auto v) { std::memcpy(dst, &v, sizeof v); };
  if (type == 'F') {
    if (size == 4) {
      float v = 0;
      const auto r = std::from_chars(first, last, v);
      if (r.ec != std::errc() || r.ptr != last) return false;
      store(v);
    } else {
      double v = 0;
      const auto r = std::from_chars(first, last, v);
      if (r.ec != std::errc() || r.ptr != last) return false;
      store(v);
    }
    return true;
  }
  const unsigned bits = 8 * size;
  if (type == 'I') {
    std::int64_t v = 0;
    const auto r = std::from_chars(first, last, v);
    if (r.ec != std::errc() || r.ptr != last) return false;
    if (bits < 64 && (v < -(std::int64_t{1} << (bits - 1)) || v >= (std::int64_t{1} << (bits - 1))))
      return false;
    switch (size) {
      case 1:
        store(static_cast<std::int8_t>(v));
        break;
      case 2:
        store(static_cast<std::int16_t>(v));
        break;
      case 4:
        store(static_cast<std::int32_t>(v));
        break;
      default:
        store(v);
    }
    return true;
  }
  std::uint64_t v = 0;
  const auto r = std::from_chars(first, last, v);
  if (r.ec != std::errc() || r.ptr != last) return false;
  if (bits < 64 && v >= (std::uint64_t{1} << bits)) return false;
  switch (size) {
    case 1:
      store(static_cast<std::uint8_t>(v));
      break;
    case 2:
      store(static_cast<std::uint16_t>(v));
      break;
    case 4:
      store(static_cast<std::uint32_t>(v));
      break;
    default:
      store(v);
  }
  return true;
}

/// Where the values of one field lie: point i's first value at base + i * stride.
struct Column {
  const unsigned char* base = nullptr;
  std::size_t stride = 0;
  char type = 'F';
  unsigned size = 4;
  explicit operator bool() const { return base != nullptr; }
  double at(std::size_t i) const { return valueAt(base + i * stride, type, size); }
};

int fieldIndex(const Header& h, const char* name) {
  for (std::size_t i = 0; i < h.fields.size(); ++i)
    if (h.fields[i].name == name) return static_cast<int>(i);
  return -1;
}

/// The point data of one file being read: the header, where the body starts and how big it is.
class PointData {
 public:
  PointData(const Header& h, const std::string& bytes, const std::string& path)
      : h_(h), bytes_(bytes), path_(path), n_(h.points), step_(h.point_step) {}

  /// Refuses a header whose points cannot be in the file or that lacks x, y, z (before anything
  /// is allocated for the points).
  void check() const {
    // In no encoding more than 88 bytes per byte of the file (LZF, the densest, expands 88 times).
    if (n_ > (88 * fileSize() + 64) / step_)
      refuseSizes("more bytes of point data than a file of " + std::to_string(fileSize()) +
                  " bytes can hold");
    for (const char* f : {"x", "y", "z"})
      if (fieldIndex(h_, f) < 0) throw IoError("PCD '" + path_ + "' has no '" + f + "' field");
    const int rgb = colourField();
    if (rgb >= 0 && h_.fields[rgb].size != 4)
      throw IoError("cannot read PCD '" + path_ + "': field '" + h_.fields[rgb].name +
                    "' has SIZE " + std::to_string(h_.fields[rgb].size) +
                    " (a packed colour has 4 bytes)");
  }

  /// The points as a cloud (decoding ASCII or LZF first).
  PointCloudRGB read() {
    PointCloudRGB out;
    if (n_ == 0) return out;
    data_ = reinterpret_cast<const unsigned char*>(bytes_.data()) + h_.data_offset;
    if (h_.encoding == Encoding::kAscii) {
      decodeAscii();
    } else if (h_.encoding == Encoding::kBinary) {
      if (n_ > body() / step_)
        refuseSizes("but the file is truncated (" + std::to_string(body()) + " bytes)");
    } else {
      decompress();
    }
    toCloud(out);
    return out;
  }

 private:
  std::uint64_t fileSize() const { return bytes_.size(); }
  std::size_t body() const { return fileSize() > h_.data_offset ? fileSize() - h_.data_offset : 0; }
  int colourField() const {
    const int rgb = fieldIndex(h_, "rgb");
    return rgb >= 0 ? rgb : fieldIndex(h_, "rgba");
  }
  [[noreturn]] void refuseSizes(const std::string& why) const {
    throw IoError("cannot read PCD '" + path_ + "': the header announces " + std::to_string(n_) +
                  " points of " + std::to_string(step_) + " bytes, " + why);
  }

  /// ASCII points, one a line, into buffer_.
  void decodeAscii() {
    std::uint64_t values = 0;
    for (const auto& f : h_.fields) values += f.count;
    // Each value takes at least one character and one separator.
    if (n_ > (body() + 1) / (2 * values))
      refuseSizes("but the file holds only " + std::to_string(body()) + " bytes of ASCII data");
    buffer_.resize(n_ * step_);
    std::size_t pos = h_.data_offset;
    int line_no = h_.lines;
    std::uint64_t i = 0;
    std::vector<std::string_view> words;
    while (i < n_) {
      if (pos >= bytes_.size())
        throw IoError("cannot read PCD '" + path_ + "': the file ends after " + std::to_string(i) +
                      " of " + std::to_string(n_) + " points");
      std::size_t end = bytes_.find('\n', pos);
      if (end == std::string::npos) end = bytes_.size();
      const std::string_view line(bytes_.data() + pos, end - pos);
      pos = end + 1;
      ++line_no;
      words = splitWords(line);
      if (!words.empty() && words.back() == "\r") words.pop_back();
      if (!words.empty() && words.back().back() == '\r') words.back().remove_suffix(1);
      if (words.empty()) continue;
      parseAsciiPoint(words, values, line_no, buffer_.data() + i * step_);
      ++i;
    }
    data_ = buffer_.data();
  }

  void parseAsciiPoint(const std::vector<std::string_view>& words, std::uint64_t values,
                       int line_no, unsigned char* point) const {
    const auto refuseLine = [&](const std::string& why) {
      throw IoError("cannot read PCD '" + path_ + "': line " + std::to_string(line_no) + ": " +
                    why);
    };
    if (words.size() != values)
      refuseLine(std::to_string(words.size()) + " values, expected " + std::to_string(values));
    std::size_t w = 0;
    for (const auto& f : h_.fields)
      for (std::uint64_t c = 0; c < f.count; ++c, ++w)
        if (!parseValue(words[w], f.type, f.size, point + f.offset + c * f.size))
          refuseLine("'" + std::string(words[w]) + "' is not a value of field '" + f.name +
                     "' (TYPE " + f.type + ", SIZE " + std::to_string(f.size) + ")");
  }

  /// binary_compressed: LZF of all x, then all y, ... into buffer_.
  void decompress() {
    // The body starts with the compressed and the uncompressed size (uint32, as PCL writes them).
    std::uint32_t sizes[2] = {0, 0};
    if (body() < sizeof sizes) refuseSizes("but the compressed data has no size header");
    std::memcpy(sizes, data_, sizeof sizes);
    const std::uint64_t compressed = sizes[0], uncompressed = sizes[1];
    if (compressed > body() - sizeof sizes)
      refuseSizes("but its data claims " + std::to_string(compressed) +
                  " compressed bytes, more than the " + std::to_string(body() - sizeof sizes) +
                  " the file holds");
    if (uncompressed != n_ * step_)
      refuseSizes("but its data claims " + std::to_string(uncompressed) + " uncompressed bytes");
    if (uncompressed > 88 * compressed + 8)
      refuseSizes("but " + std::to_string(compressed) + " compressed bytes cannot hold " +
                  std::to_string(uncompressed) + " bytes");
    buffer_.resize(uncompressed);
    if (!lzfDecompress(data_ + sizeof sizes, compressed, buffer_.data(), buffer_.size()))
      throw IoError("cannot read PCD '" + path_ + "': the compressed data is corrupt (LZF)");
    data_ = buffer_.data();
    field_major_ = true;
  }

  Column column(int index) const {
    Column c;
    if (index < 0) return c;
    const Field& f = h_.fields[static_cast<std::size_t>(index)];
    c.base = data_ + (field_major_ ? n_ * f.offset : f.offset);
    c.stride = field_major_ ? f.size * f.count : step_;
    c.type = f.type;
    c.size = f.size;
    return c;
  }
  Column column(const char* name) const { return column(fieldIndex(h_, name)); }

  /// Positions, packed colours (white without) and normals from the decoded points.
  void toCloud(PointCloudRGB& out) const {
    const bool has_normals = fieldIndex(h_, "normal_x") >= 0;
    const Column x = column("x"), y = column("y"), z = column("z"), colour = column(colourField());
    const Column nx = column("normal_x"), ny = column("normal_y"), nz = column("normal_z");
    const auto f = [](const Column& c, std::size_t i) {
      if (!c) return 0.f;
      const double v = c.at(i);  // a double beyond float's range becomes an infinity, as in PCL
      constexpr double kMax = std::numeric_limits<float>::max();
      if (v > kMax) return std::numeric_limits<float>::infinity();
      if (v < -kMax) return -std::numeric_limits<float>::infinity();
      return static_cast<float>(v);
    };
    out.points.resize(n_);
    out.colors.resize(n_);
    if (has_normals) out.normals.resize(n_);
    for (std::size_t i = 0; i < n_; ++i) {
      out.points[i] = Eigen::Vector3f(f(x, i), f(y, i), f(z, i));
      if (colour) {
        std::uint32_t bits = 0;
        std::memcpy(&bits, colour.base + i * colour.stride, 4);
        out.colors[i] = {static_cast<std::uint8_t>(bits >> 16),
                         static_cast<std::uint8_t>(bits >> 8), static_cast<std::uint8_t>(bits)};
      } else {
        out.colors[i] = {255, 255, 255};
      }
      if (has_normals) out.normals[i] = Eigen::Vector3f(f(nx, i), f(ny, i), f(nz, i));
    }
  }

  const Header& h_;
  const std::string& bytes_;
  const std::string& path_;
  const std::uint64_t n_, step_;
  const unsigned char* data_ = nullptr;  // the points as stored or as decoded into buffer_
  std::vector<unsigned char> buffer_;    // decoded points (ASCII, compressed)
  bool field_major_ = false;             // binary_compressed stores all x, then all y, ...
};

}  // namespace

PointCloudRGB parsePcd(const std::string& bytes, const std::string& path) {
  const Header h = HeaderParser(bytes, path).parse();
  PointData points(h, bytes, path);
  points.check();
  return points.read();
}

}  // namespace mapfuse::io::detail
