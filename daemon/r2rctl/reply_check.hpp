// The types r2rctl relies on in r2rd's replies, checked before anything is rendered: a socket that greets like
// r2rd and then sends other types (another program, another version, a hostile peer) is reported with the
// field that was wrong ("status: plant.in_flight is a string, expected an integer"), never a crash.
#pragma once

#include <initializer_list>
#include <string>

#include <nlohmann/json.hpp>

namespace r2r::ctl {

// Allowed JSON types of one field, or-ed.
enum JsonType : unsigned {
  kNull = 1u << 0,
  kBool = 1u << 1,
  kInt = 1u << 2,   // an integer (a number with a fraction is not)
  kNum = 1u << 3,   // any number, integers included
  kStr = 1u << 4,
  kArr = 1u << 5,
  kObj = 1u << 6,
  kAny = 0x7f,
};

// One field: a dotted path ("plant.last_error.message"; "operations[]" is every element of an array,
// "operations[].k" a field of each), its types, and whether it must be present. A path below an absent or
// null parent is not checked (the parent's own entry says whether it may be absent).
struct FieldRule {
  const char* path;
  unsigned types;
  bool required = true;
};

// "" when `value` satisfies every rule; else the first problem, "PATH is TYPE, expected TYPES" or
// "PATH is missing".
std::string check_fields(const nlohmann::json& value, std::initializer_list<FieldRule> rules);

// The rules of each reply r2rctl renders: "" when `result` (the "result" member of a reply to `method`) has
// every field the tables read with the right type, else "METHOD reply: PROBLEM".
std::string check_result(const std::string& method, const nlohmann::json& result);
// A whole reply line ({"id", "result"} or {"id", "error": {"code", "name", "message"}}).
std::string check_reply(const nlohmann::json& reply);
// The greeting ({"r2rd": version, "protocol": n, ...}).
std::string check_greeting(const nlohmann::json& greeting);
// An event of a subscription ({"event": kind, "data": {...}}), as `watch` renders it.
std::string check_event(const nlohmann::json& event);
// One operation record (history, watch, status.last).
std::string check_record(const nlohmann::json& record);

// The name of a JSON value's type in words ("a string", "an integer", "null", ...).
std::string type_words(const nlohmann::json& value);

}  // namespace r2r::ctl
