// Entity tags, conditional GET, gzip and the response body cache.
#include "server/http_cache.hpp"

#include <zlib.h>

#include <array>
#include <cstdio>
#include <functional>
#include <limits>

namespace swinglab::server {
namespace {

// Below this a gzip body saves less than a TCP segment and costs a zlib
// stream: small JSON answers and problems go out as they are.
constexpr std::size_t kMinCompressedBytes = 1024;
// zlib's default level: about 6x smaller JSON at a fraction of level 9's cost.
constexpr int kGzipLevel = 6;
// windowBits 15 (32 KiB, the maximum) + 16 selects the gzip wrapper in zlib.
constexpr int kGzipWindowBits = 15 + 16;
constexpr int kZlibMemLevel = 8;  // zlib's default
// Appended inside the quotes of a tag for its gzip representation.
constexpr std::string_view kGzipTagSuffix = "-gzip";

std::string_view trim(std::string_view text) {
  while (!text.empty() && (text.front() == ' ' || text.front() == '\t')) text.remove_prefix(1);
  while (!text.empty() && (text.back() == ' ' || text.back() == '\t')) text.remove_suffix(1);
  return text;
}

// Calls `each` with every comma-separated element of a field value, trimmed.
template <typename Each>
void for_each_element(std::string_view field, Each each) {
  while (!field.empty()) {
    const std::size_t comma = field.find(',');
    const std::string_view element = trim(field.substr(0, comma));
    if (!element.empty()) each(element);
    if (comma == std::string_view::npos) break;
    field.remove_prefix(comma + 1);
  }
}

// A qvalue (RFC 9110 section 12.4.2: "0" [ "." 0*3DIGIT ] or "1" [ "." 0*3"0" ])
// in thousandths; nullopt when it is not one.
std::optional<int> qvalue_thousandths(std::string_view text) {
  if (text.empty() || (text[0] != '0' && text[0] != '1')) return std::nullopt;
  const int whole = text[0] - '0';
  if (text.size() == 1) return whole * 1000;
  if (text[1] != '.' || text.size() > 5) return std::nullopt;
  int fraction = 0;
  int scale = 100;
  for (char c : text.substr(2)) {
    if (c < '0' || c > '9') return std::nullopt;
    fraction += (c - '0') * scale;
    scale /= 10;
  }
  if (whole == 1 && fraction != 0) return std::nullopt;
  return whole * 1000 + fraction;
}

// The weight of one Accept-Encoding element ("gzip;q=0.5" -> 500) in
// thousandths; 1000 when it names none, 0 when the weight is malformed (so a
// garbled q never enables a coding).
int quality(std::string_view parameters) {
  std::size_t at = parameters.find(';');
  while (at != std::string_view::npos) {
    parameters.remove_prefix(at + 1);
    const std::string_view parameter = trim(parameters.substr(0, parameters.find(';')));
    if (parameter.size() > 2 && (parameter[0] == 'q' || parameter[0] == 'Q') && parameter[1] == '=') {
      return qvalue_thousandths(parameter.substr(2)).value_or(0);
    }
    at = parameters.find(';');
  }
  return 1000;
}

bool is_compressible(std::string_view content_type) {
  return content_type.starts_with("text/") || content_type.starts_with("application/json") ||
         content_type.starts_with("application/problem+json") || content_type.starts_with("image/svg+xml");
}

std::string* find_header(Response& response, std::string_view wanted) {
  for (auto& [name, value] : response.headers) {
    if (iequals(name, wanted)) return &value;
  }
  return nullptr;
}

// The gzip form of a tagged body, from the cache when it has been made before.
std::shared_ptr<const std::string> gzip_for(std::string_view body, const std::string* etag, ResponseCache* cache) {
  const std::string key = etag != nullptr ? "gzip " + *etag : std::string();
  if (cache != nullptr && etag != nullptr) {
    if (std::shared_ptr<const std::string> hit = cache->find(key)) return hit;
  }
  std::optional<std::string> compressed = gzip_compress(body);
  if (!compressed) return nullptr;
  if (cache != nullptr && etag != nullptr) return cache->insert(key, std::move(*compressed));
  return std::make_shared<const std::string>(std::move(*compressed));
}

}  // namespace

void add_vary(Response& response, std::string_view token) {
  for (auto& [name, value] : response.headers) {
    if (iequals(name, "vary")) {
      if (value.find(token) == std::string::npos) value += ", " + std::string(token);
      return;
    }
  }
  response.headers.emplace_back("Vary", std::string(token));
}

std::shared_ptr<const std::string> ResponseCache::find(const std::string& key) {
  std::lock_guard lock(mutex_);
  const auto entry = entries_.find(key);
  if (entry == entries_.end()) return nullptr;
  order_.splice(order_.begin(), order_, entry->second.position);
  return entry->second.body;
}

std::shared_ptr<const std::string> ResponseCache::insert(const std::string& key, std::string body) {
  auto shared = std::make_shared<const std::string>(std::move(body));
  if (shared->size() > budget_) return shared;
  std::lock_guard lock(mutex_);
  const auto existing = entries_.find(key);
  if (existing != entries_.end()) return existing->second.body;
  evict_to(budget_ - shared->size());
  order_.push_front(key);
  entries_.emplace(key, Entry{shared, order_.begin()});
  bytes_ += shared->size();
  return shared;
}

std::size_t ResponseCache::bytes() const {
  std::lock_guard lock(mutex_);
  return bytes_;
}

void ResponseCache::evict_to(std::size_t budget) {
  while (bytes_ > budget && !order_.empty()) {
    const auto entry = entries_.find(order_.back());
    bytes_ -= entry->second.body->size();
    entries_.erase(entry);
    order_.pop_back();
  }
}

std::string entity_tag(std::string_view tag) { return "\"" + std::string(tag) + "\""; }

std::string content_digest(std::string_view bytes) {
  std::array<char, 17> hex{};
  std::snprintf(hex.data(), hex.size(), "%016zx", std::hash<std::string_view>{}(bytes));
  return std::string(hex.data(), 16);
}

bool if_none_match_hits(std::string_view field, std::string_view etag) {
  const auto opaque = [](std::string_view tag) { return tag.starts_with("W/") ? tag.substr(2) : tag; };
  bool hit = false;
  for_each_element(field, [&](std::string_view element) {
    if (element == "*" || opaque(element) == opaque(etag)) hit = true;
  });
  return hit;
}

bool accepts_gzip(std::optional<std::string_view> field) {
  if (!field) return false;
  std::optional<int> gzip;
  std::optional<int> any;
  for_each_element(*field, [&](std::string_view element) {
    const std::string_view coding = trim(element.substr(0, element.find(';')));
    if (iequals(coding, "gzip") || iequals(coding, "x-gzip")) gzip = quality(element);
    if (coding == "*") any = quality(element);
  });
  if (gzip) return *gzip > 0;
  return any.value_or(0) > 0;
}

std::optional<std::string> gzip_compress(std::string_view bytes) {
  if (bytes.size() > std::numeric_limits<uInt>::max()) return std::nullopt;
  z_stream stream{};
  if (deflateInit2(&stream, kGzipLevel, Z_DEFLATED, kGzipWindowBits, kZlibMemLevel, Z_DEFAULT_STRATEGY) != Z_OK) {
    return std::nullopt;
  }
  std::string out(deflateBound(&stream, static_cast<uLong>(bytes.size())), '\0');
  stream.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(bytes.data()));
  stream.avail_in = static_cast<uInt>(bytes.size());
  stream.next_out = reinterpret_cast<Bytef*>(out.data());
  stream.avail_out = static_cast<uInt>(out.size());
  const int status = deflate(&stream, Z_FINISH);
  out.resize(stream.total_out);
  deflateEnd(&stream);
  if (status != Z_STREAM_END) return std::nullopt;
  return out;
}

ConditionalRequest conditional_request(const Request& request) {
  ConditionalRequest conditions;
  conditions.get_or_head = request.method == "GET" || request.method == "HEAD";
  if (!conditions.get_or_head) return conditions;
  if (auto field = request.header("accept-encoding")) conditions.accept_encoding = std::string(*field);
  if (auto field = request.header("if-none-match")) conditions.if_none_match = std::string(*field);
  return conditions;
}

void finish_get(const ConditionalRequest& request, Response& response, ResponseCache* cache) {
  if (!request.get_or_head || response.status != 200) return;
  const bool compress = find_header(response, "content-encoding") == nullptr &&
                        response.content().size() >= kMinCompressedBytes && is_compressible(response.content_type);
  if (compress) add_vary(response, "Accept-Encoding");
  // Found after add_vary, which may grow the header list; no header is added
  // below while it is in use.
  std::string* etag = find_header(response, "etag");
  const bool gzip = compress && accepts_gzip(request.accept_encoding);
  // The encoded bytes are another representation, with a tag of their own.
  if (gzip && etag != nullptr && etag->size() >= 2) etag->insert(etag->size() - 1, kGzipTagSuffix);
  if (etag != nullptr && request.if_none_match && if_none_match_hits(*request.if_none_match, *etag)) {
    response.status = 304;
    response.body.clear();
    response.shared_body.reset();
    return;
  }
  if (!gzip) return;
  std::shared_ptr<const std::string> compressed = gzip_for(response.content(), etag, cache);
  if (!compressed) {  // sent as it is, under its own tag: compression is an optimisation
    if (etag != nullptr) etag->erase(etag->size() - 1 - kGzipTagSuffix.size(), kGzipTagSuffix.size());
    return;
  }
  response.body.clear();
  response.shared_body = std::move(compressed);
  response.headers.emplace_back("Content-Encoding", "gzip");
}

}  // namespace swinglab::server
