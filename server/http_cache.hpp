// HTTP caching and compression of GET responses (RFC 9110 sections 8.8.3,
// 12.5.3 and 13.1.2): entity tags and If-None-Match -> 304, gzip when the
// client accepts it, and a byte-bounded cache of serialised bodies and their
// gzip forms so that a repeated GET does no JSON or compression work.
#pragma once

#include <cstddef>
#include <list>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>

#include "server/http_message.hpp"

namespace swinglab::server {

// A byte-bounded least-recently-used map of response bodies by key. Keys name
// the content exactly (a hash of the stored bytes and everything else the body
// depends on), so an entry never goes stale and is only ever evicted.
// Thread-safe; bodies are shared, never copied under the lock.
class ResponseCache {
 public:
  explicit ResponseCache(std::size_t byte_budget) : budget_(byte_budget) {}

  std::shared_ptr<const std::string> find(const std::string& key);
  // Keeps `body` under `key` (a body larger than the whole budget is not kept)
  // and returns it shared.
  std::shared_ptr<const std::string> insert(const std::string& key, std::string body);
  std::size_t bytes() const;

 private:
  using Order = std::list<std::string>;
  struct Entry {
    std::shared_ptr<const std::string> body;
    Order::iterator position;
  };
  void evict_to(std::size_t budget);

  std::size_t budget_;
  std::size_t bytes_ = 0;
  mutable std::mutex mutex_;
  Order order_;  // most recently used first
  std::unordered_map<std::string, Entry> entries_;
};

// Adds `token` to the response's one Vary header (a second Vary header would
// replace the first when the response is written).
void add_vary(Response& response, std::string_view token);

// `tag` quoted as a strong entity tag: "tag".
std::string entity_tag(std::string_view tag);

// A hex digest of `bytes` for entity tags and cache keys (64-bit, not
// cryptographic: it names content the server itself stored).
std::string content_digest(std::string_view bytes);

// True when an If-None-Match field value matches `etag` by the weak
// comparison of RFC 9110 section 8.8.3.2 ("*" matches any).
bool if_none_match_hits(std::string_view field, std::string_view etag);

// True when an Accept-Encoding field value accepts gzip (q > 0, named or by
// "*"); an absent field accepts only the identity coding.
bool accepts_gzip(std::optional<std::string_view> field);

// `bytes` in the gzip format (RFC 1952); nullopt if zlib fails.
std::optional<std::string> gzip_compress(std::string_view bytes);

// What finish_get needs of a request, kept before the request is handed over.
struct ConditionalRequest {
  bool get_or_head = false;
  std::optional<std::string> accept_encoding;
  std::optional<std::string> if_none_match;
};
ConditionalRequest conditional_request(const Request& request);

// The last step of every GET and HEAD: a 200 whose content type is text-like
// and whose body is worth compressing is sent gzip-encoded when the request
// accepts it (Vary: Accept-Encoding; the entity tag gets a "-gzip" suffix, as
// the encoded bytes are another representation), and a response with an
// entity tag that the request's If-None-Match matches becomes a bodiless 304.
// With a cache, the gzip form of a tagged body is compressed once.
void finish_get(const ConditionalRequest& request, Response& response, ResponseCache* cache);

}  // namespace swinglab::server
