// The scene's table of keys, private to drift::core: one KeyRule a key (its dotted path,
// what it accepts, its line of `drift info --keys`, how it sets a Scene and how it writes
// one back). scene_keys.cpp holds the table and the helpers that messages share,
// scene_tables.cpp the rules of the arrays of tables ([[release]], [[attribute]]), and
// scene.cpp the parser, which walks a TOML document through the table and then checks
// the rules that tie keys together.
#pragma once

#include <functional>
#include <string>
#include <utility>
#include <vector>

#define TOML_HEADER_ONLY 1
#define TOML_EXCEPTIONS 1
#include <toml++/toml.h>

#include "drift/scene.hpp"

namespace drift::scene_keys {

/// A value that failed its rule; the caller adds the key and the source.
struct BadValue {
  std::string what;
};
/// A value inside a key's value that failed its rule (a key of a [[release]] table): the
/// caller adds the source.
struct BadPart {
  std::string key, what, got;
};

struct KeyRule {
  std::string path;      ///< dotted key
  std::string accepted;  ///< what values are accepted, for messages and docs
  std::string doc;       ///< one line for `drift info --keys`
  std::function<void(const toml::node&, Scene&)> apply;
  std::function<void(toml::table&, const Scene&)> emit;
};

/// Every key, in the order `drift info --keys` and the resolved config.toml give them.
const std::vector<KeyRule>& rules();
/// The rule of the dotted key `path`, or null.
const KeyRule* find_rule(const std::string& path);
/// What a message about the unknown key `path` lists: the keys of its table, or, when
/// the table itself is unknown, the tables and the top-level keys.
std::string known_under(const std::string& path);
/// The leaves of table t (the values the rules take: a key with a rule is a leaf even when
/// its value is a table), with their dotted paths.
void collect_leaves(const toml::table& t, const std::string& prefix,
                    std::vector<std::pair<std::string, const toml::node*>>& out);
/// The value of `--set key=text` as a table {v = value}: TOML when it parses, else a string.
toml::table parse_override_value(const std::string& text);

/// The [[release]] tables and the [[attribute]] tables (scene_tables.cpp).
KeyRule releases();
KeyRule user_attribute_tables();

/// A number as the resolved TOML writes it.
std::string show_number(double v);
/// A number as a message shows it: 10 significant digits, no trailing zeros (0.2, 1, 1e-07).
std::string short_number(double v);
/// A value as a message shows it: on one line, at most 60 characters.
std::string show(const toml::node& n);
std::string join(const std::vector<std::string>& v, const char* sep = ", ");
/// Sets the value at dotted `path` of root, making the tables on the way.
void insert_path(toml::table& root, const std::string& path, toml::node&& value);
/// An integer or a float node as a double; else BadValue{"a number"}.
double as_number(const toml::node& n);

}  // namespace drift::scene_keys
