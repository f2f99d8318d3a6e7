#include "m3p/common/tolerant_xml.hpp"

#include <algorithm>
#include <charconv>
#include <fstream>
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

std::string ReadTextFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "", "cannot open the file");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw InputError(path, "", "cannot read the file");
  return text.str();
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

  XmlTag ReadStartTag(int line) {
    XmlTag tag;
    tag.line = line;
    tag.name = Word("/>=<\"'");
    if (tag.name.empty()) Fail(line, "expected an element name after '<'");
    for (;;) {
      SkipSpace();
      if (AtEnd()) Fail(line, "expected '>' or '/>' closing <" + tag.name + ">");
      if (At('>')) break;
      if (At('/')) {
        Advance();
        if (!At('>')) Fail(line_, "expected '/>' in <" + tag.name + ">");
        break;
      }
      std::string key = Word("/>=<\"'");
      if (key.empty()) Fail(line_, "expected an attribute name in <" + tag.name + ">, got '" + text_[pos_] + "'");
      SkipSpace();
      std::string value;
      if (At('=')) {
        Advance();
        SkipSpace();
        if (At('"') || At('\'')) {
          const char quote = text_[pos_];
          const int value_line = line_;
          Advance();
          const std::size_t begin = pos_;
          if (!SkipTo(quote)) Fail(value_line, "expected the closing quote of " + tag.name + "." + key);
          value = text_.substr(begin, pos_ - begin);
          Advance();
        } else {
          value = UnquotedValue();
        }
      }
      tag.attributes.emplace_back(std::move(key), std::move(value));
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
