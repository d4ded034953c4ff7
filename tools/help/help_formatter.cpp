// SPDX-License-Identifier: Apache-2.0
#include "tools/help/help_formatter.h"

#include <vector>

namespace rigcal {
namespace {

// Words of `text` on lines of at most `width` columns; a newline in the text
// ends a line.
std::vector<std::string> Wrap(const std::string& text, size_t width) {
  std::vector<std::string> lines;
  std::string line, word;
  auto flush_word = [&] {
    if (word.empty()) return;
    if (!line.empty() && line.size() + 1 + word.size() > width) {
      lines.push_back(line);
      line.clear();
    }
    line += (line.empty() ? "" : " ") + word;
    word.clear();
  };
  for (const char c : text) {
    if (c == ' ' || c == '\n') {
      flush_word();
      if (c == '\n') {
        lines.push_back(line);
        line.clear();
      }
    } else {
      word += c;
    }
  }
  flush_word();
  if (!line.empty()) lines.push_back(line);
  return lines;
}

class HelpFormatter : public CLI::Formatter {
 public:
  explicit HelpFormatter(std::string program) : program_(std::move(program)) {}

  std::string make_option(const CLI::Option* opt, bool is_positional) const override {
    std::string out = "  " + make_option_name(opt, is_positional) + make_option_opts(opt) + "\n";
    for (const std::string& line : Wrap(make_option_desc(opt), kHelpWidth - kDescriptionIndent)) {
      out += std::string(kDescriptionIndent, ' ') + line + "\n";
    }
    return out;
  }
  std::string make_description(const CLI::App* app) const override {
    std::string out;
    for (const std::string& line : Wrap(app->get_description(), kHelpWidth)) out += line + "\n";
    return out;
  }
  std::string make_usage(const CLI::App* app, std::string name) const override {
    // A command's app is named after the command alone, for its messages
    // ("rigcal calibrate: ..." prefixes it); the usage line names the program too.
    if (name.rfind(program_, 0) != 0) name = program_ + " " + name;
    return CLI::Formatter::make_usage(app, name);
  }

 private:
  static constexpr size_t kHelpWidth = 96;
  static constexpr size_t kDescriptionIndent = 6;
  std::string program_;
};

}  // namespace

std::shared_ptr<CLI::Formatter> MakeHelpFormatter(std::string program) {
  return std::make_shared<HelpFormatter>(std::move(program));
}

}  // namespace rigcal
