#pragma once
// A tolerant scanner for the authors' XML files (FIRM-OMPL setups and roadmaps), which are not well
// formed: attribute values may be unquoted (`x = 7.0`), '=' may have spaces around it, there are several
// top-level elements, and a comment may contain "<!--" (the first "-->" closes it), as TinyXML accepted.
// Comments are removed first, then every start tag <Name attr = value .../> or <Name ...> is collected
// with its attributes (values quoted with ' or ", or unquoted up to whitespace, '>' or "/>"); closing
// tags, declarations and text are skipped. Errors are InputErrors naming the source and the line.

#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace m3p {

struct XmlTag {
  std::string name;
  std::vector<std::pair<std::string, std::string>> attributes;  ///< in file order
  int line = 0;                                                 ///< 1-based line of the '<'

  const std::string* Find(std::string_view key) const {
    for (const auto& [k, v] : attributes)
      if (k == key) return &v;
    return nullptr;
  }
};

/// The whole file as text; InputError naming the path when it cannot be read.
std::string ReadTextFile(const std::string& path);

/// The start tags of `text` in file order; `source` names it in errors.
std::vector<XmlTag> ScanXmlTags(const std::string& text, const std::string& source);

bool IsXmlSpace(char c);
/// The whole of `text` as a number (a leading '+' allowed); nullopt otherwise.
std::optional<double> ParseDouble(std::string_view text);
std::optional<int> ParseInt(std::string_view text);

}  // namespace m3p
