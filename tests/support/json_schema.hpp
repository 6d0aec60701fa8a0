// A small JSON Schema (2020-12 subset) checker for the API tests: every answer a test gets is
// checked against the schema docs/openapi.json gives for its route, method and status. It
// knows what the document uses: $ref (to #/components/schemas/...), type (a name or a list),
// enum, const, required, properties, additionalProperties (false or a schema), items, oneOf,
// anyOf, minimum, maximum, minLength, pattern. Anything else in a schema is ignored.
#pragma once

#include <regex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace isac::testing {

// The schema errors of `value` against `schema` (empty when it validates); `root` resolves $ref.
inline void schema_errors(const nlohmann::json& value, const nlohmann::json& schema, const nlohmann::json& root,
                          const std::string& where, std::vector<std::string>& errors) {
  if (!schema.is_object()) return;
  if (schema.contains("$ref")) {
    const std::string ref = schema["$ref"].get<std::string>();
    if (ref.rfind("#/", 0) != 0) {
      errors.push_back(where + ": unsupported $ref " + ref);
      return;
    }
    schema_errors(value, root.at(nlohmann::json::json_pointer(ref.substr(1))), root, where, errors);
    return;
  }
  const auto type_ok = [&](const std::string& t) {
    if (t == "object") return value.is_object();
    if (t == "array") return value.is_array();
    if (t == "string") return value.is_string();
    if (t == "integer") return value.is_number_integer() || value.is_number_unsigned();
    if (t == "number") return value.is_number();
    if (t == "boolean") return value.is_boolean();
    if (t == "null") return value.is_null();
    return false;
  };
  if (schema.contains("type")) {
    bool ok = false;
    if (schema["type"].is_array()) {
      for (const auto& t : schema["type"]) ok = ok || type_ok(t.get<std::string>());
    } else {
      ok = type_ok(schema["type"].get<std::string>());
    }
    if (!ok) {
      errors.push_back(where + ": " + value.dump().substr(0, 80) + " is not of type " + schema["type"].dump());
      return;
    }
  }
  if (schema.contains("const") && value != schema["const"]) {
    errors.push_back(where + ": " + value.dump() + " is not " + schema["const"].dump());
  }
  if (schema.contains("enum")) {
    bool found = false;
    for (const auto& e : schema["enum"]) found = found || e == value;
    if (!found) errors.push_back(where + ": " + value.dump() + " is not one of " + schema["enum"].dump());
  }
  for (const char* key : {"oneOf", "anyOf"}) {
    if (!schema.contains(key)) continue;
    int matches = 0;
    for (const auto& option : schema[key]) {
      std::vector<std::string> e;
      schema_errors(value, option, root, where, e);
      matches += e.empty();
    }
    if (std::string(key) == "oneOf" ? matches != 1 : matches < 1) {
      errors.push_back(where + ": " + value.dump().substr(0, 80) + " matches " + std::to_string(matches) + " of " +
                       key);
    }
  }
  if (value.is_number()) {
    if (schema.contains("minimum") && value.get<double>() < schema["minimum"].get<double>()) {
      errors.push_back(where + ": " + value.dump() + " below the minimum " + schema["minimum"].dump());
    }
    if (schema.contains("maximum") && value.get<double>() > schema["maximum"].get<double>()) {
      errors.push_back(where + ": " + value.dump() + " above the maximum " + schema["maximum"].dump());
    }
  }
  if (value.is_string()) {
    const std::string text = value.get<std::string>();
    if (schema.contains("minLength") && text.size() < schema["minLength"].get<size_t>()) {
      errors.push_back(where + ": \"" + text + "\" shorter than " + schema["minLength"].dump());
    }
    if (schema.contains("pattern") && !std::regex_search(text, std::regex(schema["pattern"].get<std::string>()))) {
      errors.push_back(where + ": \"" + text.substr(0, 80) + "\" does not match " + schema["pattern"].dump());
    }
  }
  if (value.is_object()) {
    if (schema.contains("required")) {
      for (const auto& key : schema["required"]) {
        if (!value.contains(key.get<std::string>())) errors.push_back(where + ": missing " + key.get<std::string>());
      }
    }
    const nlohmann::json properties = schema.value("properties", nlohmann::json::object());
    for (const auto& [key, item] : value.items()) {
      if (properties.contains(key)) {
        schema_errors(item, properties[key], root, where + "." + key, errors);
      } else if (schema.contains("additionalProperties")) {
        const nlohmann::json& extra = schema["additionalProperties"];
        if (extra.is_boolean() && !extra.get<bool>()) {
          errors.push_back(where + ": unexpected key " + key);
        } else if (extra.is_object()) {
          schema_errors(item, extra, root, where + "." + key, errors);
        }
      }
    }
  }
  if (value.is_array() && schema.contains("items")) {
    for (size_t i = 0; i < value.size(); ++i) {
      schema_errors(value[i], schema["items"], root, where + "[" + std::to_string(i) + "]", errors);
    }
  }
}

// The schema errors of an answer of `method` (lower case) on `path` (an OpenAPI path key) with
// `status` and `content_type` against OpenAPI document `doc`; "no schema" when it lists none.
inline std::vector<std::string> response_schema_errors(const nlohmann::json& doc, const std::string& path,
                                                       const std::string& method, int status,
                                                       const std::string& content_type, const nlohmann::json& body) {
  std::vector<std::string> errors;
  const auto op = doc["paths"][path][method];
  const std::string code = std::to_string(status);
  if (!op["responses"].contains(code)) return {method + " " + path + ": status " + code + " not documented"};
  const nlohmann::json& response = op["responses"][code];
  const std::string type = content_type.substr(0, content_type.find(';'));
  if (!response.contains("content") || !response["content"].contains(type)) {
    return {method + " " + path + " " + code + ": content type " + type + " not documented"};
  }
  const nlohmann::json& media = response["content"][type];
  if (!media.contains("schema")) return errors;
  schema_errors(body, media["schema"], doc, method + " " + path + " " + code, errors);
  return errors;
}

}  // namespace isac::testing
