// Field tables of the JSON documents: for each field its name, description and
// how to read it from the C++ value. One table both writes a document and
// describes it as a JSON Schema (the OpenAPI document's components/schemas), so
// the two cannot drift: a field's JSON type comes from the C++ type its getter
// returns (bool, integer, number, string, std::optional, ranges, nested tables),
// and only what that type does not say (a format, an enum, a bound, a number
// that may be non-finite and so written as null) is stated beside it.
//
// Header-only, and nlohmann_json is private to the libraries that include it:
// include it only from .cpp files (pipeline, server); documents leave as text.
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <functional>
#include <optional>
#include <ranges>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

namespace swinglab::json_fields {

using nlohmann::json;

// What a field's C++ type does not say.
struct Meta {
  std::string_view format = {};          // "date-time", "uri", ...
  std::vector<std::string> values = {};  // the closed set of a string (an enum)
  bool nullable = false;    // may be null besides its type (a non-finite number is written as null)
  bool optional = false;    // not required; a std::nullopt from the getter leaves the field out
  std::optional<double> minimum = {};
  std::optional<double> maximum = {};
  std::optional<json> example = {};
};

namespace detail {

template <class T> struct is_optional : std::false_type {};
template <class T> struct is_optional<std::optional<T>> : std::true_type {};
template <class T> struct is_array : std::false_type {};
template <class T, std::size_t N> struct is_array<std::array<T, N>> : std::true_type {};
template <class T> inline constexpr bool dependent_false = false;

template <class T>
using bare = std::remove_cvref_t<T>;

template <class T>
constexpr bool is_text = std::is_convertible_v<const T&, std::string_view>;

}  // namespace detail

// `schema` that also admits null: a second type, or anyOf for a $ref.
inline json with_null(json schema) {
  if (schema.contains("$ref")) return json{{"anyOf", json::array({std::move(schema), json{{"type", "null"}}})}};
  json& type = schema["type"];
  if (type.is_string()) type = json::array({type, "null"});
  else if (type.is_array() && std::find(type.begin(), type.end(), "null") == type.end()) type.push_back("null");
  if (schema.contains("enum")) schema["enum"].push_back(nullptr);
  return schema;
}

// The JSON Schema of a C++ value type.
template <class T>
json schema_of() {
  using U = detail::bare<T>;
  if constexpr (std::is_same_v<U, bool>) {
    return {{"type", "boolean"}};
  } else if constexpr (std::is_integral_v<U>) {
    json schema = {{"type", "integer"}, {"format", "int64"}};
    if constexpr (std::is_unsigned_v<U>) schema["minimum"] = 0;
    return schema;
  } else if constexpr (std::is_floating_point_v<U>) {
    return {{"type", "number"}};
  } else if constexpr (detail::is_text<U>) {
    return {{"type", "string"}};
  } else if constexpr (detail::is_optional<U>::value) {
    return with_null(schema_of<typename U::value_type>());
  } else if constexpr (detail::is_array<U>::value) {
    return {{"type", "array"},
            {"items", schema_of<typename U::value_type>()},
            {"minItems", std::tuple_size_v<U>},
            {"maxItems", std::tuple_size_v<U>}};
  } else if constexpr (std::ranges::range<U>) {
    return {{"type", "array"}, {"items", schema_of<std::ranges::range_value_t<U>>()}};
  } else {
    static_assert(detail::dependent_false<U>, "json_fields: no JSON type for this C++ type");
  }
}

// The JSON value of a C++ value (the writer that schema_of<T> describes).
template <class T>
json value_of(const T& value) {
  using U = detail::bare<T>;
  if constexpr (std::is_same_v<U, bool> || std::is_arithmetic_v<U>) {
    return json(value);
  } else if constexpr (detail::is_text<U>) {
    return json(std::string(std::string_view(value)));
  } else if constexpr (detail::is_optional<U>::value) {
    return value ? value_of(*value) : json(nullptr);
  } else if constexpr (std::ranges::range<U>) {
    json out = json::array();
    // As the range's value type: a std::vector<bool> yields proxy references.
    for (const auto& item : value) out.push_back(value_of<std::ranges::range_value_t<U>>(item));
    return out;
  } else {
    static_assert(detail::dependent_false<U>, "json_fields: no JSON value for this C++ type");
  }
}

// One named schema of components/schemas, with the named schemas it refers to.
class Node {
 public:
  Node(std::string name, std::string description) : name_(std::move(name)), description_(std::move(description)) {}
  Node(const Node&) = delete;
  Node& operator=(const Node&) = delete;
  virtual ~Node() = default;

  const std::string& name() const { return name_; }
  virtual json schema() const = 0;
  json ref() const { return {{"$ref", "#/components/schemas/" + name_}}; }

  // Adds this schema and every schema it refers to, by name, to `components`.
  void collect(json& components) const {
    if (components.contains(name_)) return;
    components[name_] = schema();
    for (const Node* node : uses_) node->collect(components);
  }

 protected:
  std::string name_;
  std::string description_;
  std::vector<const Node*> uses_;
};

inline void apply(json& schema, std::string_view description, const Meta& meta) {
  if (!meta.format.empty()) schema["format"] = meta.format;
  if (!meta.values.empty()) schema["enum"] = meta.values;
  if (meta.minimum) schema["minimum"] = *meta.minimum;
  if (meta.maximum) schema["maximum"] = *meta.maximum;
  if (meta.nullable) schema = with_null(std::move(schema));
  if (!description.empty()) schema["description"] = description;
  if (meta.example) schema["examples"] = json::array({*meta.example});
}

// The table of a JSON object written from a T.
template <class T>
class Object : public Node {
 public:
  // closed: no properties besides the table's (additionalProperties: false).
  Object(std::string name, std::string description, bool closed = true)
      : Node(std::move(name), std::move(description)), closed_(closed) {}

  // A field of a plain type; get(const T&) returns its value.
  template <class F>
  Object& field(std::string name, std::string_view description, F get, Meta meta = {}) {
    using R = detail::bare<std::invoke_result_t<F, const T&>>;
    json schema;
    if constexpr (detail::is_optional<R>::value) {
      // A field that is left out when empty is not also null.
      schema = meta.optional ? schema_of<typename R::value_type>() : schema_of<R>();
    } else {
      schema = schema_of<R>();
    }
    if (!meta.values.empty() && schema.contains("type") && schema["type"].is_array()) {
      meta.nullable = true;  // the null of an optional is a value of the enum too
      schema["type"] = "string";
    }
    apply(schema, description, meta);
    const bool skip_empty = meta.optional;
    fields_.push_back({std::move(name), std::move(schema), !meta.optional,
                       [get = std::move(get), skip_empty](const T& value, const std::string& key, json& out) {
                         decltype(auto) v = std::invoke(get, value);
                         if constexpr (detail::is_optional<R>::value) {
                           if (skip_empty && !v) return;
                         }
                         out[key] = value_of(v);
                       }});
    return *this;
  }

  // A field holding another table's object: get returns a U (or a reference to
  // one), a std::optional or a pointer of one (null when empty, or left out with
  // meta.optional), or a range of them (an array); these nest.
  template <class U, class F>
  Object& object(std::string name, std::string_view description, const Object<U>& nested, F get, Meta meta = {}) {
    using R = detail::bare<std::invoke_result_t<F, const T&>>;
    json schema;
    if constexpr (detail::is_optional<R>::value) {
      schema = meta.optional ? nested_schema<U, typename R::value_type>(nested) : nested_schema<U, R>(nested);
    } else if constexpr (std::is_pointer_v<R>) {
      schema = meta.optional ? nested_schema<U, detail::bare<std::remove_pointer_t<R>>>(nested)
                             : nested_schema<U, R>(nested);
    } else {
      schema = nested_schema<U, R>(nested);
    }
    apply(schema, description, meta);
    uses_.push_back(&nested);
    const bool skip_empty = meta.optional;
    fields_.push_back({std::move(name), std::move(schema), !meta.optional,
                       [&nested, get = std::move(get), skip_empty](const T& value, const std::string& key, json& out) {
                         decltype(auto) v = std::invoke(get, value);
                         if constexpr (detail::is_optional<R>::value || std::is_pointer_v<R>) {
                           if (skip_empty && !v) return;
                         }
                         out[key] = nested_value<U, R>(nested, v);
                       }});
    return *this;
  }

  // A field whose value the getter writes as JSON itself, described by `schema`
  // (for the few values that are neither a plain type nor one table, e.g. a
  // matrix of numbers or an object keyed by channel).
  // With meta.optional a null from the getter leaves the field out.
  template <class F>
  Object& raw(std::string name, std::string_view description, json schema, F get, Meta meta = {}) {
    apply(schema, description, meta);
    const bool skip_empty = meta.optional;
    fields_.push_back({std::move(name), std::move(schema), !meta.optional,
                       [get = std::move(get), skip_empty](const T& value, const std::string& key, json& out) {
                         json v = std::invoke(get, value);
                         if (skip_empty && v.is_null()) return;
                         out[key] = std::move(v);
                       }});
    return *this;
  }

  // Every field of another table, read from the U that get returns: a flat
  // document made of parts (a result's header and its figures).
  template <class U, class F>
  Object& merge(const Object<U>& other, F get) {
    for (const typename Object<U>::Field& f : other.fields_) {
      fields_.push_back({f.name, f.schema, f.required,
                         [write = f.write, get](const T& value, const std::string& key, json& out) {
                           write(std::invoke(get, value), key, out);
                         }});
    }
    for (const Node* node : other.uses_) uses_.push_back(node);
    return *this;
  }

  json write(const T& value) const {
    json out = json::object();
    for (const Field& f : fields_) f.write(value, f.name, out);
    return out;
  }

  json schema() const override {
    json properties = json::object();
    json required = json::array();
    for (const Field& f : fields_) {
      properties[f.name] = f.schema;
      if (f.required) required.push_back(f.name);
    }
    json out = {{"type", "object"}, {"description", description_}, {"properties", std::move(properties)}};
    if (!required.empty()) out["required"] = std::move(required);
    out["additionalProperties"] = !closed_;
    return out;
  }

 private:
  template <class>
  friend class Object;

  template <class U, class R>
  static json nested_schema(const Object<U>& nested) {
    if constexpr (std::is_same_v<R, U>) {
      return nested.ref();
    } else if constexpr (detail::is_optional<R>::value) {
      return with_null(nested_schema<U, detail::bare<typename R::value_type>>(nested));
    } else if constexpr (std::is_pointer_v<R>) {
      return with_null(nested_schema<U, detail::bare<std::remove_pointer_t<R>>>(nested));
    } else if constexpr (std::ranges::range<R>) {
      json schema = {{"type", "array"}, {"items", nested_schema<U, detail::bare<std::ranges::range_value_t<R>>>(nested)}};
      if constexpr (detail::is_array<R>::value) {
        schema["minItems"] = std::tuple_size_v<R>;
        schema["maxItems"] = std::tuple_size_v<R>;
      }
      return schema;
    } else {
      static_assert(detail::dependent_false<R>, "json_fields: the getter does not give the nested table's type");
    }
  }

  template <class U, class R>
  static json nested_value(const Object<U>& nested, const R& value) {
    if constexpr (std::is_same_v<R, U>) {
      return nested.write(value);
    } else if constexpr (detail::is_optional<R>::value || std::is_pointer_v<R>) {
      return value ? nested_value<U, detail::bare<decltype(*value)>>(nested, *value) : json(nullptr);
    } else {
      json items = json::array();
      for (const auto& item : value) items.push_back(nested_value<U, detail::bare<decltype(item)>>(nested, item));
      return items;
    }
  }

  struct Field {
    std::string name;
    json schema;
    bool required;
    std::function<void(const T&, const std::string&, json&)> write;
  };
  std::vector<Field> fields_;
  bool closed_;
};

}  // namespace swinglab::json_fields
