#pragma once
// A tolerant scanner for the authors' XML files (FIRM-OMPL setups and roadmaps), which are not well
// formed: attribute values may be unquoted (`x = 7.0`), '=' may have spaces around it, there are several
// top-level elements, and a comment may contain "<!--" (the first "-->" closes it), as TinyXML accepted.
// Comments are removed first, then every start tag <Name attr = value .../> or <Name ...> is collected
// with its attributes (values quoted with ' or ", or unquoted up to whitespace, '>' or "/>"); closing
// tags, declarations and text are skipped. An attribute whose '=' is followed by another attribute
// (`<landmark id =  x = 7.0 .../>`, a value forgotten) is kept without a value, so that a reader can
// take it as the authors' atof did (0) and say so. Errors are InputErrors naming the source and the line.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace m3p {

struct XmlAttribute {
  std::string name;
  std::string value;
  int line = 0;           ///< 1-based line of the attribute's name
  bool has_value = true;  ///< false: `name =` directly followed by another attribute (value "")
};

struct XmlTag {
  std::string name;
  std::vector<XmlAttribute> attributes;  ///< in file order
  int line = 0;                          ///< 1-based line of the '<'

  const XmlAttribute* FindAttribute(std::string_view key) const {
    for (const XmlAttribute& a : attributes)
      if (a.name == key) return &a;
    return nullptr;
  }
  const std::string* Find(std::string_view key) const {
    const XmlAttribute* a = FindAttribute(key);
    return a ? &a->value : nullptr;
  }
};

/// The whole file as text; InputError naming the path when it is not a regular file, is larger than
/// `max_bytes` (limits::kMaxScenarioFileBytes or kMaxDataFileBytes) or cannot be read.
std::string ReadTextFile(const std::string& path, std::uintmax_t max_bytes);

/// The start tags of `text` in file order; `source` names it in errors.
std::vector<XmlTag> ScanXmlTags(const std::string& text, const std::string& source);

bool IsXmlSpace(char c);
/// The whole of `text` as a number (a leading '+' allowed); nullopt otherwise.
std::optional<double> ParseDouble(std::string_view text);
std::optional<int> ParseInt(std::string_view text);

/// A number read as the authors' code read it (TinyXML's QueryDoubleAttribute, i.e. sscanf "%lf", and
/// atof): leading white space skipped, then the longest numeric prefix, the rest ignored ("18.0.0" is 18,
/// "3..0" is 3). `exact`: the prefix was the whole text (after trailing white space).
struct AtofNumber {
  double value = 0.0;
  bool exact = true;
};
/// nullopt when the text has no numeric prefix at all ("abc", ""): atof would read 0, which m3p
/// refuses rather than guess (except for an attribute without a value, see XmlAttribute::has_value).
std::optional<AtofNumber> ParseDoubleAsAtof(std::string_view text);

/// Where loaders send warnings about tolerated input ("m3p: warning: <source>: <message>" on stderr by
/// default). Tests and fuzz targets may replace it; pass nullptr to restore the default.
using InputWarningSink = void (*)(const std::string& source, const std::string& message);
void SetInputWarningSink(InputWarningSink sink);
void WarnAboutInput(const std::string& source, const std::string& message);

}  // namespace m3p
