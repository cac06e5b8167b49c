// Beast listener and per-connection session. The session only reads, calls
// dispatch() and writes; all API behaviour lives in the route table.
#include "server/http_server.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <expected>
#include <filesystem>
#include <map>
#include <mutex>
#include <optional>
#include <unordered_map>

#include <boost/asio/dispatch.hpp>
#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/asio/thread_pool.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

#include <fcntl.h>
#include <stdlib.h>
#include <unistd.h>

#include "server/metrics.hpp"
#include "server/problem.hpp"
#include "server/router.hpp"

namespace swinglab::server {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = asio::ip::tcp;

namespace {

// At the connection limit, only a connection that has waited at least this
// long for its request headers is closed for a newcomer: a real client sends
// them within milliseconds, and a connection between two keep-alive requests
// of a busy client waits microseconds.
constexpr std::chrono::seconds kEvictionMinWait{1};
// A 503 for a connection over a limit is written and drained like a 413;
// more rejections in flight than this are closed at once so that a flood of
// connections cannot hold descriptors through the rejection path.
constexpr std::size_t kMaxRejectionsInFlight = 64;
// Accept fails while the process is out of descriptors (EMFILE); retrying at
// once would spin, so it waits this long for connections to close.
constexpr std::chrono::milliseconds kAcceptRetryDelay{50};

// After a 413 the client may still be sending; reading (and discarding) for a
// moment before closing lets it see the response instead of a TCP reset.
constexpr std::chrono::seconds kLingerTimeout{2};
constexpr std::size_t kLingerMaxBytes = 1U << 20;

// Sent with every response: browsers must not guess a type other than the
// one declared (a stored log served as HTML), and a response that is not the
// UI may load nothing and be framed by no one.
constexpr char kNoSniff[] = "nosniff";
constexpr char kDefaultContentSecurityPolicy[] = "default-src 'none'; frame-ancestors 'none'";

class Session;

}  // namespace

struct HttpServer::State : std::enable_shared_from_this<HttpServer::State> {
  State(asio::io_context& io_context, const ServerConfig& server_config, Services& server_services)
      : io(io_context),
        config(server_config),
        services(server_services),
        acceptor(asio::make_strand(io_context)),
        handlers(static_cast<std::size_t>(std::max(1, server_config.handler_threads))) {}

  asio::io_context& io;
  const ServerConfig& config;
  Services& services;
  tcp::acceptor acceptor;
  asio::thread_pool handlers;
  std::atomic<bool> stopping{false};
  std::atomic<std::size_t> active{0};
  std::atomic<std::size_t> rejecting{0};
  asio::steady_timer accept_retry{acceptor.get_executor()};
  std::mutex sessions_mutex;
  std::unordered_map<Session*, std::weak_ptr<Session>> sessions;
  // Open connections per client address; guarded by sessions_mutex.
  std::map<asio::ip::address, std::size_t> per_client;

  void accept();
  void on_accept(boost::beast::error_code ec, boost::asio::ip::tcp::socket socket);
  // Picks the connection that has waited longest for request headers and
  // closes it; false when none has waited long enough to be a slow client.
  bool evict_slowest();
  void reject(tcp::socket socket, Metrics::Rejection reason);
};

namespace {

// The request target as sent, with every byte that is not printable ASCII
// (controls, spaces, non-ASCII) as %XX, so that a client can neither forge
// log lines nor write raw bytes into the log; the target's own %XX escapes
// stay as they are.
std::string printable_target(std::string_view target) {
  return percent_encode_except(target, [](unsigned char byte) { return byte > 0x20 && byte < 0x7F; });
}

// `note` names the limit behind a response that no request produced.
void write_access_log(const std::string& method, const std::string& path, int status, std::size_t bytes,
                      double milliseconds, const char* note = nullptr) {
  // One fputs per line keeps lines whole when several io threads log at once.
  char figures[96];
  std::snprintf(figures, sizeof figures, " %d %zuB %.1fms", status, bytes, milliseconds);
  std::string line = method + ' ' + printable_target(path) + figures;
  if (note != nullptr) (line += ' ') += note;
  line += '\n';
  std::fputs(line.c_str(), stderr);
}

std::string_view to_std(boost::beast::string_view view) { return {view.data(), view.size()}; }

// A body read that failed on the spool file's side (disk full, quota, the
// process' file size limit, an I/O error), not on the socket's: the client is
// still there to be told.
bool spool_write_failed(const boost::beast::error_code& ec) {
  namespace errc = boost::system::errc;
  return ec == errc::no_space_on_device || ec == errc::file_too_large || ec == errc::io_error ||
         ec == errc::read_only_file_system || ec.value() == EDQUOT;
}

std::string target_path(std::string_view target) {
  return std::string(target.substr(0, target.find('?')));
}

// dispatch() contains handler failures itself; this catch is the last resort
// so that nothing escapes into the handler pool, where it would end the process.
Response answer(Request request, Services& services) {
  try {
    return dispatch(std::move(request), services);
  } catch (...) {
    std::fputs("error: a request escaped dispatch with an exception\n", stderr);
    return internal_error_response();
  }
}

// The framing rules of RFC 9112 that Beast leaves to the application: an
// HTTP/1.1 request names exactly one Host (section 3.2), and a body in a
// transfer coding other than plain chunked cannot be delimited or decoded here
// (section 6.1), so it must not be read as "no body". nullopt when acceptable.
std::optional<ApiError> refuse_framing(const http::request_header<>& header) {
  const auto [first_host, end_host] = header.equal_range(http::field::host);
  const std::ptrdiff_t hosts = std::distance(first_host, end_host);
  if (hosts > 1) return ApiError{ApiErrorKind::MalformedRequest, "The request has more than one Host header.", {}, {}};
  if (hosts == 0 && header.version() >= 11) {
    return ApiError{ApiErrorKind::MalformedRequest, "An HTTP/1.1 request needs a Host header.", {}, {}};
  }
  std::vector<std::string> codings;
  const auto [first_coding, end_coding] = header.equal_range(http::field::transfer_encoding);
  for (auto field = first_coding; field != end_coding; ++field) {
    for (const auto& coding : http::token_list{field->value()}) codings.push_back(to_lower(to_std(coding)));
  }
  if (codings.empty() || (codings.size() == 1 && codings.front() == "chunked")) return std::nullopt;
  for (const std::string& coding : codings) {
    if (coding != "chunked") {
      return ApiError{ApiErrorKind::NotImplemented,
                      "Transfer-Encoding \"" + coding + "\" is not supported; send chunked or Content-Length.", {}, {}};
    }
  }
  return ApiError{ApiErrorKind::MalformedRequest, "The request is chunked more than once.", {}, {}};
}

// An unlinked temporary file in dir (empty: the system's temporary folder) to
// receive a request body: it has no name, so it disappears with its descriptor,
// also when the server is killed.
std::expected<http::file_body::value_type, std::string> open_spool_file(const std::string& dir) {
  std::error_code ignored;
  std::string path = (dir.empty() ? std::filesystem::temp_directory_path(ignored).string() : dir) +
                     "/swinglab-body-XXXXXX";
  const int fd = ::mkostemp(path.data(), O_CLOEXEC);
  if (fd < 0) return std::unexpected(path + ": " + std::strerror(errno));
  ::unlink(path.c_str());
  beast::file file;
  file.native_handle(fd);
  http::file_body::value_type body;
  beast::error_code ec;
  body.reset(std::move(file), ec);
  if (ec) return std::unexpected(ec.message());
  return body;
}

class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(tcp::socket socket, asio::ip::address client, std::shared_ptr<HttpServer::State> state)
      : stream_(std::move(socket)), client_(std::move(client)), state_(std::move(state)) {}

  ~Session() {
    state_->active.fetch_sub(1);
    std::lock_guard lock(state_->sessions_mutex);
    state_->sessions.erase(this);
    const auto count = state_->per_client.find(client_);
    if (count != state_->per_client.end() && --count->second == 0) state_->per_client.erase(count);
  }

  // Since when the connection has waited for request headers (nullopt while
  // a request is in progress); read from the acceptor's strand.
  std::optional<std::chrono::steady_clock::time_point> waiting_since() const {
    const std::int64_t ticks = waiting_since_.load();
    if (ticks == 0) return std::nullopt;
    return std::chrono::steady_clock::time_point(std::chrono::steady_clock::duration(ticks));
  }

  // Claims the session for eviction; false when another accept already has.
  bool claim_for_eviction() { return !evicting_.exchange(true); }

  // Runs on the session's strand: closes the connection if it is still only
  // waiting for headers (a request that has started is left to finish).
  void evict() {
    if (waiting_since_.load() != 0) return close();
    evicting_.store(false);  // its request arrived meanwhile: it may be picked again later
  }

  void run() {
    {
      std::lock_guard lock(state_->sessions_mutex);
      state_->sessions.emplace(this, weak_from_this());
    }
    asio::dispatch(stream_.get_executor(), [self = shared_from_this()] { self->read_header(); });
  }

  // Runs on the session's strand: an idle connection is closed now, a busy
  // one after its response.
  void stop_if_idle() {
    if (!busy_) close();
  }

  asio::any_io_executor executor() { return stream_.get_executor(); }

 private:
  void read_header() {
    if (state_->stopping.load()) return close();
    parser_.reset();
    spool_parser_.reset();
    host_.clear();
    header_parser_.emplace();
    header_parser_->header_limit(static_cast<std::uint32_t>(state_->config.header_limit));
    header_parser_->body_limit(state_->config.body_limit);
    // One deadline for the whole header, set once: trickling bytes does not
    // extend it.
    stream_.expires_after(first_request_ ? state_->config.header_timeout : state_->config.idle_timeout);
    waiting_since_.store(std::chrono::steady_clock::now().time_since_epoch().count());
    http::async_read_header(stream_, buffer_, *header_parser_,
                            [self = shared_from_this()](beast::error_code ec, std::size_t) { self->on_header(ec); });
  }

  void on_header(beast::error_code ec) {
    waiting_since_.store(0);
    host_ = std::string(to_std(header_parser_->get()[http::field::host]));
    if (ec) {
      // Beast refuses a Content-Length above the body limit as soon as the
      // header is complete.
      if (ec == http::error::body_limit) {
        started_ = std::chrono::steady_clock::now();
        method_ = std::string(header_parser_->get().method_string());
        path_ = target_path(to_std(header_parser_->get().target()));
        return reject_too_large();
      }
      if (ec == http::error::header_limit) {
        started_ = std::chrono::steady_clock::now();
        return write_problem({ApiErrorKind::MalformedRequest, "The request headers exceed the header limit.", {}, {}},
                             431, "-", "-");
      }
      // Only a genuine HTTP syntax error earns a 400; a closed, reset or
      // timed-out connection has nobody left to answer.
      const bool syntax_error = ec.category() == beast::error_code(http::error::bad_method).category() &&
                                ec != http::error::end_of_stream && ec != http::error::partial_message;
      if (!syntax_error) return close();
      started_ = std::chrono::steady_clock::now();
      return write_problem({ApiErrorKind::MalformedRequest, "The request is not valid HTTP/1.1.", {}, {}}, 400, "-",
                           "-");
    }
    busy_ = true;
    first_request_ = false;
    started_ = std::chrono::steady_clock::now();
    const auto& header = header_parser_->get();
    method_ = std::string(header.method_string());
    path_ = target_path(to_std(header.target()));
    if (std::optional<ApiError> refused = refuse_framing(header)) {
      // The body cannot be delimited: answer, then drain and close.
      linger_ = true;
      return write_problem(*refused, status_for(refused->kind), method_, path_);
    }
    const boost::optional<std::uint64_t> length = header_parser_->content_length();
    if (length && *length > state_->config.body_limit) return reject_too_large();
    const auto expect = header.find(http::field::expect);
    const bool continue_first = expect != header.end() && beast::iequals(expect->value(), "100-continue");
    const unsigned version = header.version();
    if (!prepare_body_parser(length)) return;
    if (continue_first) {
      auto cont = std::make_shared<http::response<http::empty_body>>(http::status::continue_, version);
      stream_.expires_after(state_->config.read_timeout);
      return http::async_write(stream_, *cont,
                               [self = shared_from_this(), cont](beast::error_code write_ec, std::size_t) {
                                 if (write_ec) return self->close();
                                 self->read_body();
                               });
    }
    read_body();
  }

  // Turns the header's parser into the body's: a large or chunked body goes to
  // a spool file as it arrives, any other is read into memory. False when no
  // spool file can be made; the problem is being written then.
  bool prepare_body_parser(const boost::optional<std::uint64_t>& length) {
    const bool spool = header_parser_->chunked() || (length && *length > state_->config.spool_threshold);
    if (!spool) {
      parser_.emplace(std::move(*header_parser_));
      parser_->body_limit(state_->config.body_limit);
      header_parser_.reset();
      return true;
    }
    std::expected<http::file_body::value_type, std::string> file = open_spool_file(state_->config.spool_dir);
    if (!file) {
      std::fputs(("error: cannot spool a request body: " + file.error() + "\n").c_str(), stderr);
      linger_ = true;
      write_problem({ApiErrorKind::Internal, "The server cannot store the request body now.", {}, {}}, 500, method_,
                    path_);
      return false;
    }
    spool_parser_.emplace(std::move(*header_parser_));
    spool_parser_->body_limit(state_->config.body_limit);
    spool_parser_->get().body() = std::move(*file);
    header_parser_.reset();
    return true;
  }

  void read_body() {
    stream_.expires_after(state_->config.read_timeout);
    const auto done = [self = shared_from_this()](beast::error_code ec, std::size_t) { self->on_body(ec); };
    if (spool_parser_) return http::async_read(stream_, buffer_, *spool_parser_, done);
    http::async_read(stream_, buffer_, *parser_, done);
  }

  void on_body(beast::error_code ec) {
    if (ec == http::error::body_limit) return reject_too_large();
    if (ec && spool_parser_ && spool_write_failed(ec)) {
      std::fputs(("error: cannot spool a request body: " + ec.message() + "\n").c_str(), stderr);
      linger_ = true;  // the rest of the body is still on its way
      return write_problem({ApiErrorKind::InsufficientStorage,
                            "The server has no room for the request body now; nothing was stored.", {}, {}},
                           507, method_, path_);
    }
    if (ec) return close();
    if (!spool_parser_) {
      http::request<http::string_body> message = parser_->release();
      RequestBody body(std::move(message.body()));
      return hand_over(message, std::move(body));
    }
    http::request<http::file_body> message = spool_parser_->release();
    std::expected<io::MappedFile, io::MappedFile::Error> mapped =
        io::MappedFile::of_descriptor(message.body().file().native_handle());
    if (!mapped) {
      std::fputs(("error: cannot map a spooled request body: " + mapped.error().message + "\n").c_str(), stderr);
      return write_problem({ApiErrorKind::Internal, "The server cannot read the request body now.", {}, {}}, 500,
                           method_, path_);
    }
    // The map outlives the descriptor, which closes with the message.
    hand_over(message, RequestBody(std::make_shared<const io::MappedFile>(std::move(*mapped))));
  }

  // Runs the handler of a complete message, whose body is given moved or mapped.
  template <typename Body>
  void hand_over(const http::request<Body>& message, RequestBody body) {
    std::vector<std::pair<std::string, std::string>> headers;
    for (const auto& field : message) headers.emplace_back(std::string(field.name_string()), std::string(field.value()));
    Request request = make_request(method_, to_std(message.target()), std::move(headers), std::move(body));
    const bool head = message.method() == http::verb::head;
    const bool client_keep_alive = message.keep_alive();
    const unsigned version = message.version();
    if (std::optional<Response> quick = answer_quickly(request, state_->services)) {
      return write(std::move(*quick), version, head, !client_keep_alive);
    }
    // The handler runs on the handler pool; the work guard keeps io.run()
    // going (graceful shutdown included) until the response is back on this
    // session's strand and written.
    asio::post(state_->handlers, [self = shared_from_this(), request = std::move(request), version, head,
                                  client_keep_alive, work = asio::make_work_guard(state_->io)]() mutable {
      Response response = answer(std::move(request), self->state_->services);
      asio::post(self->stream_.get_executor(),
                 [self, response = std::move(response), version, head, client_keep_alive, work]() mutable {
                   self->write(std::move(response), version, head, !client_keep_alive);
                 });
    });
  }

  void reject_too_large() {
    linger_ = true;
    write_problem({ApiErrorKind::PayloadTooLarge,
                   "The request body exceeds the limit of " + std::to_string(state_->config.body_limit) + " bytes.",
                   {},
                   {}},
                  413, method_, path_);
  }

  void write_problem(const ApiError& error, int status, const std::string& method, const std::string& path) {
    if (method_.empty()) method_ = method;
    if (path_.empty()) path_ = path;
    Response response = problem_response(error, path_);
    response.status = status;
    make_problem_type_absolute(response, problem_base_url(host_, state_->config));
    write(std::move(response), 11, false, true);
  }

  template <typename Body>
  void set_head(http::response<Body>& message, const Response& response) {
    message.set(http::field::server, "swinglab");
    if (!response.content_type.empty()) message.set(http::field::content_type, response.content_type);
    message.set("X-Content-Type-Options", kNoSniff);
    message.set("Content-Security-Policy", kDefaultContentSecurityPolicy);
    // A route's own policy (the UI's) replaces the default.
    for (const auto& [name, value] : response.headers) message.set(name, value);
  }

  void write(Response response, unsigned version, bool head, bool close_after) {
    const bool keep = !close_after && !linger_ && state_->config.keep_alive && !state_->stopping.load();
    status_ = response.status;
    stream_.expires_after(state_->config.read_timeout);
    if (response.shared_body) return write_shared(std::move(response), version, head, keep);
    auto message = std::make_shared<http::response<http::string_body>>(
        static_cast<http::status>(response.status), version);
    set_head(*message, response);
    message->body() = std::move(response.body);
    message->prepare_payload();
    const std::size_t bytes = message->body().size();
    if (head) message->body().clear();
    message->keep_alive(keep);
    http::async_write(stream_, *message,
                      [self = shared_from_this(), message, keep, bytes](beast::error_code ec, std::size_t) {
                        self->on_write(ec, keep, bytes);
                      });
  }

  // A body shared with the response cache goes out from the cache's bytes,
  // kept alive until the write completes.
  void write_shared(Response response, unsigned version, bool head, bool keep) {
    using SpanBody = http::span_body<const char>;
    auto message = std::make_shared<http::response<SpanBody>>(static_cast<http::status>(response.status), version);
    set_head(*message, response);
    std::shared_ptr<const std::string> shared = std::move(response.shared_body);
    message->body() = SpanBody::value_type(shared->data(), shared->size());
    message->prepare_payload();
    const std::size_t bytes = shared->size();
    if (head) message->body() = SpanBody::value_type();
    message->keep_alive(keep);
    http::async_write(stream_, *message,
                      [self = shared_from_this(), message, shared, keep, bytes](beast::error_code ec, std::size_t) {
                        self->on_write(ec, keep, bytes);
                      });
  }

  void on_write(beast::error_code ec, bool keep, std::size_t bytes) {
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started_).count();
    write_access_log(method_, path_, status_, bytes, ms);
    state_->services.metrics.observe(status_, ms / 1000.0);
    method_.clear();
    path_.clear();
    busy_ = false;
    if (ec) return close();
    if (linger_) return linger();
    if (!keep) return close();
    read_header();
  }

  void linger() {
    beast::error_code ignored;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
    stream_.expires_after(kLingerTimeout);
    drain_.resize(64 * 1024);
    drain();
  }

  void drain() {
    stream_.async_read_some(asio::buffer(drain_), [self = shared_from_this()](beast::error_code ec, std::size_t n) {
      self->drained_ += n;
      if (ec || self->drained_ > kLingerMaxBytes) return self->close();
      self->drain();
    });
  }

  void close() {
    beast::error_code ignored;
    stream_.socket().shutdown(tcp::socket::shutdown_both, ignored);
    stream_.socket().close(ignored);
  }

  beast::tcp_stream stream_;
  asio::ip::address client_;
  std::shared_ptr<HttpServer::State> state_;
  std::atomic<std::chrono::steady_clock::rep> waiting_since_{0};
  std::atomic<bool> evicting_{false};
  beast::flat_buffer buffer_;
  // The header is read alone, then the parser becomes one of the other two:
  // the body in memory, or spooled to a file (ServerConfig::spool_threshold).
  std::optional<http::request_parser<http::empty_body>> header_parser_;
  std::optional<http::request_parser<http::string_body>> parser_;
  std::optional<http::request_parser<http::file_body>> spool_parser_;
  std::string host_;  // the request's Host header, for absolute problem types
  bool busy_ = false;
  bool first_request_ = true;
  bool linger_ = false;
  std::vector<char> drain_;
  std::size_t drained_ = 0;
  std::string method_;
  std::string path_;
  int status_ = 0;
  std::chrono::steady_clock::time_point started_;
};

// The 503 for a connection over a limit: written without reading the
// request, then the connection is drained for a moment like after a 413 so
// the client sees the answer rather than a reset.
class Rejection : public std::enable_shared_from_this<Rejection> {
 public:
  Rejection(tcp::socket socket, std::atomic<std::size_t>& in_flight)
      : stream_(std::move(socket)), in_flight_(in_flight), started_(std::chrono::steady_clock::now()) {}
  ~Rejection() { in_flight_.fetch_sub(1); }

  // Writes the 503 and returns its size in bytes.
  std::size_t run() {
    static const std::string kBody =
        "{\"type\":\"/docs/problems#busy\",\"title\":\"Too many connections\",\"status\":503,"
        "\"detail\":\"The server is at its connection limit; retry in a moment.\"}";
    static const std::string kBusy =
        "HTTP/1.1 503 Service Unavailable\r\nServer: swinglab\r\nContent-Type: application/problem+json\r\n"
        "Connection: close\r\nX-Content-Type-Options: nosniff\r\nRetry-After: 1\r\nContent-Length: " +
        std::to_string(kBody.size()) + "\r\n\r\n" + kBody;
    stream_.expires_after(kLingerTimeout);
    asio::async_write(stream_, asio::buffer(kBusy), [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) return;
      beast::error_code ignored;
      self->stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
      self->drain();
    });
    return kBody.size();
  }

  double elapsed_ms() const {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started_).count();
  }

 private:
  void drain() {
    stream_.async_read_some(asio::buffer(buffer_), [self = shared_from_this()](beast::error_code ec, std::size_t n) {
      self->drained_ += n;
      if (ec || self->drained_ > kLingerMaxBytes) return;
      self->drain();
    });
  }

  beast::tcp_stream stream_;
  std::atomic<std::size_t>& in_flight_;
  std::chrono::steady_clock::time_point started_;
  std::array<char, 4096> buffer_{};
  std::size_t drained_ = 0;
};

}  // namespace

void HttpServer::State::accept() {
  acceptor.async_accept(asio::make_strand(io), [self = shared_from_this()](beast::error_code ec, tcp::socket socket) {
    self->on_accept(ec, std::move(socket));
  });
}

void HttpServer::State::on_accept(beast::error_code ec, tcp::socket socket) {
  if (stopping.load() || !acceptor.is_open()) return;
  if (ec) {
    std::fprintf(stderr, "error: accept failed: %s\n", ec.message().c_str());
    accept_retry.expires_after(kAcceptRetryDelay);
    accept_retry.async_wait([self = shared_from_this()](beast::error_code) { self->accept(); });
    return;
  }
  beast::error_code peer_ec;
  const asio::ip::address client = socket.remote_endpoint(peer_ec).address();
  if (peer_ec) {
    accept();  // reset before we looked: nobody to answer
    return;
  }
  std::optional<Metrics::Rejection> refused;
  {
    std::lock_guard lock(sessions_mutex);
    const auto held = per_client.find(client);
    if (held != per_client.end() && held->second >= config.max_connections_per_client) {
      refused = Metrics::Rejection::ClientLimit;
    }
  }
  if (!refused && active.load() >= config.max_connections && !evict_slowest()) {
    refused = Metrics::Rejection::ConnectionLimit;
  }
  if (refused) {
    reject(std::move(socket), *refused);
  } else {
    active.fetch_add(1);
    {
      std::lock_guard lock(sessions_mutex);
      ++per_client[client];
    }
    std::make_shared<Session>(std::move(socket), client, shared_from_this())->run();
  }
  accept();
}

bool HttpServer::State::evict_slowest() {
  const auto now = std::chrono::steady_clock::now();
  std::shared_ptr<Session> slowest;
  std::chrono::steady_clock::time_point oldest = now - kEvictionMinWait;
  {
    std::lock_guard lock(sessions_mutex);
    for (auto& [raw, weak] : sessions) {
      std::shared_ptr<Session> session = weak.lock();
      if (!session) continue;
      const std::optional<std::chrono::steady_clock::time_point> since = session->waiting_since();
      if (since && *since <= oldest) {
        oldest = *since;
        slowest = std::move(session);
      }
    }
  }
  if (!slowest || !slowest->claim_for_eviction()) return false;
  services.metrics.evict();
  asio::post(slowest->executor(), [slowest] { slowest->evict(); });
  return true;
}

void HttpServer::State::reject(tcp::socket socket, Metrics::Rejection reason) {
  services.metrics.reject(reason);
  const char* limit = reason == Metrics::Rejection::ClientLimit ? "max_connections_per_client" : "max_connections";
  if (rejecting.fetch_add(1) >= kMaxRejectionsInFlight) {
    rejecting.fetch_sub(1);
    beast::error_code ignored;
    socket.close(ignored);
    write_access_log("-", "-", 503, 0, 0.0, limit);
    services.metrics.observe(503, 0.0);
    return;
  }
  auto rejection = std::make_shared<Rejection>(std::move(socket), rejecting);
  const std::size_t bytes = rejection->run();
  write_access_log("-", "-", 503, bytes, rejection->elapsed_ms(), limit);
  services.metrics.observe(503, rejection->elapsed_ms() / 1000.0);
}

HttpServer::HttpServer(std::shared_ptr<State> state) : state_(std::move(state)) {}

HttpServer::~HttpServer() = default;

std::expected<std::unique_ptr<HttpServer>, std::string> HttpServer::create(asio::io_context& io,
                                                                           const ServerConfig& config,
                                                                           Services& services) {
  auto state = std::make_shared<State>(io, config, services);
  beast::error_code ec;
  const asio::ip::address address = asio::ip::make_address(config.address, ec);
  if (ec) return std::unexpected("invalid listen address \"" + config.address + "\": " + ec.message());
  const tcp::endpoint endpoint(address, config.port);
  const std::string where = config.address + ":" + std::to_string(config.port);
  state->acceptor.open(endpoint.protocol(), ec);
  if (ec) return std::unexpected("cannot open a socket for " + where + ": " + ec.message());
  state->acceptor.set_option(asio::socket_base::reuse_address(true), ec);
  if (ec) return std::unexpected("cannot set SO_REUSEADDR on " + where + ": " + ec.message());
  state->acceptor.bind(endpoint, ec);
  if (ec) return std::unexpected("cannot bind " + where + ": " + ec.message());
  state->acceptor.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) return std::unexpected("cannot listen on " + where + ": " + ec.message());
  return std::unique_ptr<HttpServer>(new HttpServer(std::move(state)));
}

std::uint16_t HttpServer::port() const {
  beast::error_code ec;
  return state_->acceptor.local_endpoint(ec).port();
}

void HttpServer::start() {
  asio::dispatch(state_->acceptor.get_executor(), [state = state_] { state->accept(); });
}

void HttpServer::shutdown() {
  if (state_->stopping.exchange(true)) return;
  asio::dispatch(state_->acceptor.get_executor(), [state = state_] {
    beast::error_code ignored;
    state->acceptor.close(ignored);
  });
  std::vector<std::shared_ptr<Session>> live;
  {
    std::lock_guard lock(state_->sessions_mutex);
    for (auto& [raw, weak] : state_->sessions) {
      if (std::shared_ptr<Session> session = weak.lock()) live.push_back(std::move(session));
    }
  }
  for (std::shared_ptr<Session>& session : live) {
    asio::post(session->executor(), [session] { session->stop_if_idle(); });
  }
}

}  // namespace swinglab::server
