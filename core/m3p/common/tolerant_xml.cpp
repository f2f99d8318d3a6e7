#include "m3p/common/tolerant_xml.hpp"

#include <algorithm>
#include <atomic>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "m3p/common/error.hpp"

namespace m3p {

bool IsXmlSpace(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v'; }

std::optional<double> ParseDouble(std::string_view text) {
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  double value = 0.0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || ec != std::errc() || end != text.data() + text.size()) return std::nullopt;
  return value;
}

std::optional<int> ParseInt(std::string_view text) {
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  int value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || ec != std::errc() || end != text.data() + text.size()) return std::nullopt;
  return value;
}

std::optional<AtofNumber> ParseDoubleAsAtof(std::string_view text) {
  while (!text.empty() && IsXmlSpace(text.front())) text.remove_prefix(1);
  while (!text.empty() && IsXmlSpace(text.back())) text.remove_suffix(1);
  std::string_view digits = text;
  // from_chars takes no '+' (strtod does); a '-' it handles itself.
  if (!digits.empty() && digits.front() == '+') {
    digits.remove_prefix(1);
    if (!digits.empty() && (digits.front() == '+' || digits.front() == '-')) return std::nullopt;  // as strtod
  }
  double value = 0.0;
  const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
  if (end == digits.data()) return std::nullopt;  // no numeric prefix
  // Out of range: strtod gives +-HUGE_VAL (or 0 for underflow); from_chars leaves value untouched, so the
  // number is reported as infinite and refused by the caller's range checks.
  if (ec == std::errc::result_out_of_range) value = (digits.front() == '-') ? -HUGE_VAL : HUGE_VAL;
  return AtofNumber{value, end == digits.data() + digits.size()};
}

namespace {

std::atomic<InputWarningSink> g_warning_sink{nullptr};

}  // namespace

void SetInputWarningSink(InputWarningSink sink) { g_warning_sink.store(sink); }

void WarnAboutInput(const std::string& source, const std::string& message) {
  if (const InputWarningSink sink = g_warning_sink.load()) {
    sink(source, message);
    return;
  }
  std::cerr << "m3p: warning: " << source << ": " << message << "\n";
}

std::string ReadTextFile(const std::string& path, std::uintmax_t max_bytes) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (ec || !fs::exists(status)) throw InputError(path, "", "cannot open the file (it does not exist)");
  if (!fs::is_regular_file(status)) throw InputError(path, "", "expected a regular file, not a directory or device");
  const std::uintmax_t size = fs::file_size(path, ec);
  const std::string at_most = "expected a file of at most " + std::to_string(max_bytes >> 20) + " MiB";
  if (!ec && size > max_bytes) throw InputError(path, "", at_most + ", got " + std::to_string(size) + " bytes");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "", "cannot open the file");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw InputError(path, "", "cannot read the file");
  std::string out = text.str();
  // The size may have grown since it was checked (a file being written).
  if (out.size() > max_bytes) throw InputError(path, "", at_most);
  return out;
}

namespace {

bool IsSpace(char c) { return IsXmlSpace(c); }

/// Replaces every comment, "<!--" up to the first "-->" after it, by spaces (newlines are kept, so
/// line numbers stay those of the file). A "<!--" inside a comment opens nothing.
std::string StripComments(std::string text, const std::string& source) {
  std::size_t pos = 0;
  while ((pos = text.find("<!--", pos)) != std::string::npos) {
    const std::size_t end = text.find("-->", pos + 4);
    if (end == std::string::npos) {
      const int line = 1 + static_cast<int>(std::count(text.begin(), text.begin() + pos, '\n'));
      throw InputError(source, "line " + std::to_string(line), "expected '-->' closing the comment opened here");
    }
    for (std::size_t i = pos; i < end + 3; ++i)
      if (text[i] != '\n') text[i] = ' ';
    pos = end + 3;
  }
  return text;
}

/// Scans the start tags of comment-free `text` (see the file comment for the accepted syntax).
class TagScanner {
 public:
  TagScanner(const std::string& text, const std::string& source) : text_(text), source_(source) {}

  std::vector<XmlTag> Scan() {
    std::vector<XmlTag> tags;
    while (SkipTo('<')) {
      const int line = line_;
      Advance();  // '<'
      if (At('?')) {
        SkipPast("?>", line);
      } else if (At('!') || At('/')) {
        SkipPast(">", line);
      } else {
        tags.push_back(ReadStartTag(line));
      }
    }
    return tags;
  }

 private:
  static constexpr std::string_view kNameStops = "/>=<\"'";

  [[noreturn]] void Fail(int line, const std::string& expected) const {
    throw InputError(source_, "line " + std::to_string(line), expected);
  }

  bool AtEnd() const { return pos_ >= text_.size(); }
  bool At(char c) const { return !AtEnd() && text_[pos_] == c; }
  void Advance() {
    if (text_[pos_] == '\n') ++line_;
    ++pos_;
  }
  void SkipSpace() {
    while (!AtEnd() && IsSpace(text_[pos_])) Advance();
  }
  /// Moves to the next `c`; false when there is none.
  bool SkipTo(char c) {
    while (!AtEnd() && text_[pos_] != c) Advance();
    return !AtEnd();
  }
  void SkipPast(std::string_view end, int line) {
    while (!AtEnd() && text_.compare(pos_, end.size(), end) != 0) Advance();
    if (AtEnd()) Fail(line, "expected '" + std::string(end) + "' closing the markup opened here");
    for (std::size_t i = 0; i < end.size(); ++i) Advance();
  }
  /// Characters up to whitespace or any of `stops`.
  std::string Word(std::string_view stops) {
    const std::size_t begin = pos_;
    while (!AtEnd() && !IsSpace(text_[pos_]) && stops.find(text_[pos_]) == std::string_view::npos) Advance();
    return text_.substr(begin, pos_ - begin);
  }

  /// An unquoted attribute value: up to whitespace, '>' or "/>" (a '/' inside, as in a path, is kept).
  std::string UnquotedValue() {
    const std::size_t begin = pos_;
    while (!AtEnd() && !IsSpace(text_[pos_]) && !At('>') && text_.compare(pos_, 2, "/>") != 0) Advance();
    return text_.substr(begin, pos_ - begin);
  }

  static bool IsName(const std::string& word) {
    return !word.empty() &&
           std::none_of(word.begin(), word.end(), [](char c) { return kNameStops.find(c) != std::string_view::npos; });
  }

  XmlTag ReadStartTag(int line) {
    XmlTag tag;
    tag.line = line;
    tag.name = Word(kNameStops);
    if (tag.name.empty()) Fail(line, "expected an element name after '<'");
    std::string pending_key;  // a name already read as a would-be value (see below)
    int pending_line = 0;
    for (;;) {
      SkipSpace();
      if (AtEnd()) Fail(line, "expected '>' or '/>' closing <" + tag.name + ">");
      if (pending_key.empty()) {
        if (At('>')) break;
        if (At('/')) {
          Advance();
          if (!At('>')) Fail(line_, "expected '/>' in <" + tag.name + ">");
          break;
        }
      }
      XmlAttribute attribute;
      if (!pending_key.empty()) {
        attribute.name = std::move(pending_key);
        attribute.line = pending_line;
        pending_key.clear();
      } else {
        attribute.line = line_;
        attribute.name = Word(kNameStops);
        if (attribute.name.empty())
          Fail(line_, "expected an attribute name in <" + tag.name + ">, got '" + text_[pos_] + "'");
        SkipSpace();
      }
      if (At('=')) {
        Advance();
        SkipSpace();
        if (At('"') || At('\'')) {
          const char quote = text_[pos_];
          const int value_line = line_;
          Advance();
          const std::size_t begin = pos_;
          if (!SkipTo(quote)) Fail(value_line, "expected the closing quote of " + tag.name + "." + attribute.name);
          attribute.value = text_.substr(begin, pos_ - begin);
          Advance();
        } else {
          const int value_line = line_;
          attribute.value = UnquotedValue();
          // `id =  x = 7.0`: what looked like id's value is the next attribute's name (TinyXML gave up on
          // such a tag; the authors' reader then read id as atof would). Keep id without a value.
          const std::size_t after_value = pos_;
          const int after_line = line_;
          SkipSpace();
          if (At('=') && IsName(attribute.value)) {
            pending_key = std::move(attribute.value);
            pending_line = value_line;
            attribute.value.clear();
            attribute.has_value = false;
          } else {
            pos_ = after_value;
            line_ = after_line;
          }
        }
      } else {
        attribute.has_value = false;  // a bare name (`<tag flag/>`)
      }
      tag.attributes.push_back(std::move(attribute));
    }
    Advance();  // '>'
    return tag;
  }

  const std::string& text_;
  const std::string& source_;
  std::size_t pos_ = 0;
  int line_ = 1;
};

}  // namespace

std::vector<XmlTag> ScanXmlTags(const std::string& text, const std::string& source) {
  const std::string stripped = StripComments(text, source);
  return TagScanner(stripped, source).Scan();
}

}  // namespace m3p
