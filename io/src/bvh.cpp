// BVH reader and writer. The hierarchy is parsed token by token without
// recursion (a deeply nested file cannot overflow the stack); frames are parsed
// line by line with std::from_chars, so every value error names its line.
#include "nmd/io/bvh.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <unordered_map>

#include "nmd/core/error.hpp"
#include "nmd/core/read_file.hpp"
#include "nmd/core/write_file.hpp"

namespace nmd::io {
namespace {

bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
}

bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const char x = a[i] >= 'a' && a[i] <= 'z' ? static_cast<char>(a[i] - 32) : a[i];
    const char y = b[i] >= 'a' && b[i] <= 'z' ? static_cast<char>(b[i] - 32) : b[i];
    if (x != y) return false;
  }
  return true;
}

// A printable excerpt of a token for messages (fuzzed input can hold anything).
std::string quote(std::string_view tok) {
  std::string s = "'";
  for (char c : tok.substr(0, 40)) s += (c >= 32 && c < 127) ? c : '?';
  if (tok.size() > 40) s += "...";
  return s + "'";
}

struct Token {
  std::string_view text;  // empty at end of input
  long line = 0;
};

class Parser {
 public:
  Parser(std::string_view text, const std::string& source) : text_(text), source_(source) {
    if (text_.size() >= 3 && std::memcmp(text_.data(), "\xEF\xBB\xBF", 3) == 0)
      pos_ = 3;  // UTF-8 BOM
  }

  Motion parse() {
    Token t = next();
    if (!iequals(t.text, "HIERARCHY")) fail(t.line, cat("expected HIERARCHY, found ", describe(t)));
    parse_hierarchy();
    Motion m;
    for (RawJoint& r : raw_) {
      Joint j;
      j.name = std::move(r.name);
      j.parent = r.parent;
      j.offset = r.offset;
      j.channels = std::move(r.channels);
      j.end_sites = std::move(r.end_sites);
      m.skeleton.add_joint(std::move(j));
    }
    parse_motion(m);
    return m;
  }

 private:
  struct RawJoint {
    std::string name;
    int parent = -1;
    long line = 0;
    bool has_offset = false, has_channels = false;
    Eigen::Vector3d offset = Eigen::Vector3d::Zero();
    std::vector<Channel> channels;
    std::vector<Eigen::Vector3d> end_sites;
  };

  [[noreturn]] void fail(long line, const std::string& what) const {
    throw IoError(cat(source_, ":", line, ": ", what));
  }
  static std::string describe(const Token& t) {
    return t.text.empty() ? "end of file" : quote(t.text);
  }

  // Skips whitespace (counting lines) and returns the next token; braces are
  // tokens of their own.
  Token next() {
    while (pos_ < text_.size() && (is_space(text_[pos_]) || text_[pos_] == '\n')) {
      if (text_[pos_] == '\n') ++line_;
      ++pos_;
    }
    Token t{{}, line_};
    if (pos_ >= text_.size()) return t;
    const std::size_t start = pos_;
    if (text_[pos_] == '{' || text_[pos_] == '}') {
      ++pos_;
    } else {
      while (pos_ < text_.size() && !is_space(text_[pos_]) && text_[pos_] != '\n' &&
             text_[pos_] != '{' && text_[pos_] != '}')
        ++pos_;
    }
    t.text = text_.substr(start, pos_ - start);
    return t;
  }

  // The rest of the current line up to a '{' (a joint name may hold spaces).
  std::string rest_of_line_name() {
    while (pos_ < text_.size() && is_space(text_[pos_])) ++pos_;
    const std::size_t start = pos_;
    while (pos_ < text_.size() && text_[pos_] != '\n' && text_[pos_] != '{') ++pos_;
    std::size_t end = pos_;
    while (end > start && is_space(text_[end - 1])) --end;
    return std::string(text_.substr(start, end - start));
  }

  double number(const Token& t, const char* what) const {
    std::string_view s = t.text;
    if (!s.empty() && s[0] == '+') s.remove_prefix(1);
    double v = 0.0;
    const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (t.text.empty() || ec != std::errc() || p != s.data() + s.size() || s.empty())
      fail(t.line, cat("expected ", what, " (a number), found ", describe(t)));
    if (!std::isfinite(v))
      fail(t.line, cat("expected ", what, ", found the non-finite value ", quote(t.text)));
    return v;
  }

  long long integer(const Token& t, const char* what) const {
    long long v = 0;
    const char* end = t.text.data() + t.text.size();
    const auto [p, ec] = std::from_chars(t.text.data(), end, v);
    if (t.text.empty() || ec != std::errc() || p != end || v < 0)
      fail(t.line, cat("expected ", what, " (a non-negative integer), found ", describe(t)));
    return v;
  }

  void expect_open(const Token& after) {
    const Token t = next();
    if (t.text != "{")
      fail(t.line, cat("expected '{' after ", quote(after.text), ", found ", describe(t)));
  }

  Eigen::Vector3d offset_values() {
    Eigen::Vector3d o;
    for (int i = 0; i < 3; ++i) o[i] = number(next(), "an OFFSET value");
    return o;
  }

  void parse_hierarchy() {
    std::vector<int> open;  // joints whose '{' is not yet closed
    for (;;) {
      const Token t = next();
      if (t.text.empty()) {
        if (open.empty()) fail(t.line, "truncated: expected ROOT or MOTION, found end of file");
        const RawJoint& r = raw_[static_cast<std::size_t>(open.back())];
        fail(t.line,
             cat("truncated: end of file inside joint '", r.name, "' opened on line ", r.line));
      }
      const bool is_root = iequals(t.text, "ROOT");
      if (is_root || iequals(t.text, "JOINT")) {
        if (is_root != open.empty())
          fail(t.line, is_root ? "ROOT inside a joint (missing '}'?)" : "JOINT outside of a ROOT");
        RawJoint r;
        r.line = t.line;
        r.parent = open.empty() ? -1 : open.back();
        r.name = rest_of_line_name();
        if (r.name.empty()) fail(t.line, cat("expected a joint name after ", quote(t.text)));
        // A hash of the names seen: one lookup per joint (a scan of the
        // earlier joints made 100,000 siblings take seconds).
        const auto seen = name_lines_.emplace(r.name, r.line);
        if (!seen.second)
          fail(t.line,
               cat("joint name ", quote(r.name), " already used on line ", seen.first->second));
        if (raw_.size() >= kMaxBvhJoints) fail(t.line, cat("more than ", kMaxBvhJoints, " joints"));
        if (open.size() >= kMaxBvhDepth)
          fail(t.line, cat("joints nested more than ", kMaxBvhDepth, " deep"));
        expect_open(t);
        open.push_back(static_cast<int>(raw_.size()));
        raw_.push_back(std::move(r));
      } else if (iequals(t.text, "End")) {
        if (open.empty()) fail(t.line, "End Site outside of a joint");
        const Token site = next();
        if (!iequals(site.text, "Site"))
          fail(site.line, cat("expected 'Site' after 'End', found ", describe(site)));
        expect_open(site);
        const Token off = next();
        if (!iequals(off.text, "OFFSET"))
          fail(off.line, cat("expected OFFSET in End Site, found ", describe(off)));
        const Eigen::Vector3d o = offset_values();
        const Token close = next();
        if (close.text != "}")
          fail(close.line, cat("expected '}' closing the End Site, found ", describe(close)));
        raw_[static_cast<std::size_t>(open.back())].end_sites.push_back(o);
      } else if (iequals(t.text, "OFFSET")) {
        if (open.empty()) fail(t.line, "OFFSET outside of a joint");
        RawJoint& r = raw_[static_cast<std::size_t>(open.back())];
        if (r.has_offset) fail(t.line, cat("second OFFSET in joint '", r.name, "'"));
        r.offset = offset_values();
        r.has_offset = true;
      } else if (iequals(t.text, "CHANNELS")) {
        if (open.empty()) fail(t.line, "CHANNELS outside of a joint");
        RawJoint& r = raw_[static_cast<std::size_t>(open.back())];
        if (r.has_channels) fail(t.line, cat("second CHANNELS in joint '", r.name, "'"));
        r.has_channels = true;
        const long long n = integer(next(), "a channel count");
        if (n > 6)
          fail(t.line, cat("joint '", r.name, "' declares ", n, " channels; at most 6 exist"));
        for (long long c = 0; c < n; ++c) {
          const Token ct = next();
          const std::optional<Channel> ch = parse_channel(ct.text);
          if (!ch)
            fail(ct.line, cat("expected a channel name (Xposition ... Zrotation) for joint '",
                              r.name, "', found ", describe(ct)));
          if (std::find(r.channels.begin(), r.channels.end(), *ch) != r.channels.end())
            fail(ct.line, cat("channel ", channel_name(*ch), " repeated in joint '", r.name, "'"));
          r.channels.push_back(*ch);
        }
      } else if (t.text == "}") {
        if (open.empty()) fail(t.line, "'}' without an open joint");
        const RawJoint& r = raw_[static_cast<std::size_t>(open.back())];
        if (!r.has_offset)
          fail(t.line, cat("joint '", r.name, "' (line ", r.line, ") has no OFFSET"));
        open.pop_back();
      } else if (iequals(t.text, "MOTION")) {
        if (!open.empty()) {
          const RawJoint& r = raw_[static_cast<std::size_t>(open.back())];
          fail(t.line,
               cat("MOTION inside joint '", r.name, "' opened on line ", r.line, " (missing '}')"));
        }
        if (raw_.empty()) fail(t.line, "MOTION before any ROOT");
        return;
      } else {
        fail(t.line, cat("expected ROOT, JOINT, End Site, OFFSET, CHANNELS, '}' or MOTION, found ",
                         describe(t)));
      }
    }
  }

  void parse_motion(Motion& m) {
    const Token ft = next();
    if (!iequals(ft.text, "Frames:"))
      fail(ft.line, cat("expected 'Frames:', found ", describe(ft)));
    const long long frames = integer(next(), "the frame count after 'Frames:'");
    const Token f1 = next();
    const Token f2 = next();
    if (!iequals(f1.text, "Frame") || !iequals(f2.text, "Time:"))
      fail(f1.line, cat("expected 'Frame Time:', found ", describe(f1)));
    const Token tt = next();
    m.frame_time = number(tt, "the frame time");
    if (!(m.frame_time > 0.0) || m.frame_time > kMaxBvhFrameTime)
      fail(tt.line, cat("the frame time must be in (0, ", kMaxBvhFrameTime, "] seconds, found ",
                        quote(tt.text)));
    // The rest of the Frame Time line must be empty; frames start on the next line.
    while (pos_ < text_.size() && is_space(text_[pos_])) ++pos_;
    if (pos_ < text_.size() && text_[pos_] != '\n')
      fail(line_, cat("unexpected ", quote(text_.substr(pos_, 20)), " after the frame time"));

    const Index columns = m.skeleton.num_channels();
    if (columns == 0 && frames > 0)
      fail(ft.line, cat("the hierarchy has no channels, but Frames: ", frames));
    // Never trust the header for the allocation: at most one frame per line left.
    const std::size_t lines_left =
        static_cast<std::size_t>(
            std::count(text_.begin() + static_cast<std::ptrdiff_t>(pos_), text_.end(), '\n')) +
        1;
    const Index rows = static_cast<Index>(
        std::min<unsigned long long>(static_cast<unsigned long long>(frames), lines_left));
    if (static_cast<unsigned long long>(frames) > lines_left)
      fail(ft.line, cat("truncated: Frames: ", frames, " but the file has only ", lines_left - 1,
                        " lines of frame data"));
    m.values.resize(rows, columns);

    const char* p = text_.data() + pos_;
    const char* const end = text_.data() + text_.size();
    Index f = 0;
    long line = line_;
    while (p < end) {
      // p is at a '\n' ending the previous line.
      ++p;
      ++line;
      const char* eol =
          static_cast<const char*>(std::memchr(p, '\n', static_cast<std::size_t>(end - p)));
      if (!eol) eol = end;
      Index c = 0;
      double* row = f < rows ? m.values.data() + f * columns : nullptr;
      for (;;) {
        while (p < eol && is_space(*p)) ++p;
        if (p >= eol) break;
        const char* start = p;
        if (*p == '+') ++p;
        double v = 0.0;
        const auto [q, ec] = std::from_chars(p, eol, v);
        if (ec != std::errc() || (q < eol && !is_space(*q)) || !std::isfinite(v)) {
          const char* tok_end = start;
          while (tok_end < eol && !is_space(*tok_end)) ++tok_end;
          fail(line,
               cat("expected a number (value ", c + 1, " of frame ", f + 1, "), found ",
                   quote(std::string_view(start, static_cast<std::size_t>(tok_end - start)))));
        }
        if (row == nullptr)
          fail(line, cat("Frames: ", frames, " but frame data continues on this line"));
        if (c >= columns)
          fail(line, cat("frame ", f + 1, " has more than the ", columns,
                         " values the hierarchy declares"));
        row[c++] = v;
        p = q;
      }
      p = eol;
      if (c == 0) continue;  // blank line
      if (c != columns)
        fail(line, cat("frame ", f + 1, " has ", c, " values, the hierarchy declares ", columns));
      ++f;
    }
    if (f != rows || f != frames)
      fail(line, cat("truncated: Frames: ", frames, " but the file holds ", f, " frames"));
  }

  std::string_view text_;
  const std::string& source_;
  std::size_t pos_ = 0;
  long line_ = 1;
  std::vector<RawJoint> raw_;
  std::unordered_map<std::string, long> name_lines_;  // joint name -> its line
};

// Shortest text that parses back to exactly v, in fixed notation (no exponent,
// which some BVH readers reject).
void append_number(std::string& out, double v) {
  char buf[400];
  const auto [p, ec] = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed);
  if (ec != std::errc()) throw IoError(cat("cannot format the value ", v));
  out.append(buf, p);
}

void append_indent(std::string& out, std::size_t depth) {
  out.append(depth, '\t');
}

}  // namespace

Motion parse_bvh(std::string_view text, const std::string& source) {
  return Parser(text, source).parse();
}

Motion read_bvh(const std::string& path) {
  std::vector<unsigned char> bytes;
  const Status s = read_file_bytes(path, bytes, kMaxBvhBytes);
  if (!s) throw IoError(cat(path, ": ", s.message));
  return parse_bvh(std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()),
                   path);
}

std::string format_bvh(const Motion& motion) {
  const Skeleton& sk = motion.skeleton;
  if (motion.values.cols() != sk.num_channels())
    throw ShapeError(cat("format_bvh: values are ", shape_str(motion.values),
                         " but the skeleton has ", sk.num_channels(), " channels"));
  std::string out = "HIERARCHY\n";
  std::vector<int> open;
  auto close = [&] {
    const Joint& j = sk.joint(open.back());
    for (const Eigen::Vector3d& e : j.end_sites) {
      const std::size_t d = open.size();
      append_indent(out, d);
      out += "End Site\n";
      append_indent(out, d);
      out += "{\n";
      append_indent(out, d + 1);
      out += "OFFSET";
      for (int i = 0; i < 3; ++i) out += ' ', append_number(out, e[i]);
      out += '\n';
      append_indent(out, d);
      out += "}\n";
    }
    open.pop_back();
    append_indent(out, open.size());
    out += "}\n";
  };
  for (int j = 0; j < sk.num_joints(); ++j) {
    const Joint& joint = sk.joint(j);
    while (!open.empty() && open.back() != joint.parent) close();
    if (open.empty() ? joint.parent != -1 : open.back() != joint.parent)
      throw ValueError(cat("format_bvh: joint '", joint.name, "' is not in depth-first order"));
    const std::size_t d = open.size();
    append_indent(out, d);
    out += joint.parent < 0 ? "ROOT " : "JOINT ";
    out += joint.name;
    out += '\n';
    append_indent(out, d);
    out += "{\n";
    append_indent(out, d + 1);
    out += "OFFSET";
    for (int i = 0; i < 3; ++i) out += ' ', append_number(out, joint.offset[i]);
    out += '\n';
    append_indent(out, d + 1);
    out += "CHANNELS " + std::to_string(joint.channels.size());
    for (Channel c : joint.channels) out += ' ', out += channel_name(c);
    out += '\n';
    open.push_back(j);
  }
  while (!open.empty()) close();
  out += "MOTION\nFrames: " + std::to_string(motion.num_frames()) + "\nFrame Time: ";
  append_number(out, motion.frame_time);
  out += '\n';
  for (Index f = 0; f < motion.num_frames(); ++f) {
    const double* row = motion.frame(f);
    for (Index c = 0; c < motion.values.cols(); ++c) {
      if (c) out += ' ';
      append_number(out, row[c]);
    }
    out += '\n';
  }
  return out;
}

void write_bvh(const std::string& path, const Motion& motion) {
  nmd::write_file_atomic(path, format_bvh(motion));
}

}  // namespace nmd::io
