// The multipart/form-data reader: quoted parameters, RFC 8187 file names and
// the part-count cap, directly and through the upload route.
#include "server/multipart.hpp"

#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "server/metrics.hpp"
#include "server/router.hpp"
#include "server/services.hpp"
#include "storage/store.hpp"

namespace swinglab::server {
namespace {

std::string one_part(const std::string& disposition, const std::string& content = "data") {
  return "--b\r\nContent-Disposition: " + disposition + "\r\n\r\n" + content + "\r\n--b--\r\n";
}

std::string file_name_of(const std::string& disposition) {
  const auto parts = parse_multipart(one_part(disposition), "b");
  if (!parts || parts->size() != 1) return "<no part>";
  return parts->front().file_name;
}

std::string empty_parts(std::size_t count) {
  std::string body;
  for (std::size_t i = 0; i < count; ++i) body += "--b\r\n\r\n\r\n";
  return body + "--b--\r\n";
}

TEST(Multipart, QuotedFileNameKeepsEscapedQuotesAndSemicolons) {
  EXPECT_EQ(file_name_of(R"(form-data; name="file"; filename="a\"; x=\"y;z")"), R"(a"; x="y;z)");
  EXPECT_EQ(file_name_of(R"(form-data; name="file"; filename="back\\slash.csv")"), R"(back\slash.csv)");
  EXPECT_EQ(file_name_of(R"(form-data; filename="semi;colon.csv"; name="file")"), "semi;colon.csv");
  EXPECT_EQ(file_name_of("form-data; name=file; filename=plain.csv"), "plain.csv");
  const auto parts = parse_multipart(one_part(R"(form-data; name="a\"b;c"; filename="f")"), "b");
  ASSERT_TRUE(parts.has_value());
  EXPECT_EQ(parts->front().name, R"(a"b;c)");
}

TEST(Multipart, ExtendedFileNameIsPreferredAndDecoded) {
  EXPECT_EQ(file_name_of(R"(form-data; name="file"; filename="fallback.csv"; filename*=UTF-8''%C3%A9t%C3%A9.csv)"),
            "\xC3\xA9t\xC3\xA9.csv");
  EXPECT_EQ(file_name_of(R"(form-data; name="file"; filename*=iso-8859-1'en'%E9.csv)"), "\xC3\xA9.csv");
  // An unknown charset falls back to the plain parameter.
  EXPECT_EQ(file_name_of(R"(form-data; name="file"; filename="plain.csv"; filename*=koi8-r''%C1.csv)"), "plain.csv");
}

TEST(Multipart, PartCountIsCappedNamingTheLimit) {
  const auto at_limit = parse_multipart(empty_parts(kMaxMultipartParts), "b");
  ASSERT_TRUE(at_limit.has_value()) << at_limit.error();
  EXPECT_EQ(at_limit->size(), kMaxMultipartParts);
  const auto over = parse_multipart(empty_parts(kMaxMultipartParts + 1), "b");
  ASSERT_FALSE(over.has_value());
  EXPECT_NE(over.error().find(std::to_string(kMaxMultipartParts) + " parts"), std::string::npos) << over.error();
}

TEST(Multipart, BoundaryMayBeQuoted) {
  EXPECT_EQ(multipart_boundary(R"(multipart/form-data; boundary="a;b")").value_or(""), "a;b");
  EXPECT_EQ(multipart_boundary("multipart/form-data; charset=utf-8; boundary=xyz").value_or(""), "xyz");
  EXPECT_FALSE(multipart_boundary("multipart/form-data").has_value());
}

TEST(Multipart, UploadOfAMillionEmptyPartsIsRefusedAndStoresNothing) {
  ServerConfig config;
  Metrics metrics;
  storage::Store store = std::move(*storage::Store::open(":memory:"));
  Services services{store, config, metrics, {}};
  constexpr std::size_t kHostileParts = 1'000'000;
  const Response response = dispatch(
      make_request("POST", "/api/v1/logs", {{"Content-Type", "multipart/form-data; boundary=b"}}, empty_parts(kHostileParts)),
      services);
  EXPECT_EQ(response.status, 400);
  const nlohmann::json body = nlohmann::json::parse(response.body);
  EXPECT_NE(body.at("detail").get<std::string>().find("more than 64 parts"), std::string::npos) << response.body;
  EXPECT_EQ(*store.count_logs(), 0);
}

}  // namespace
}  // namespace swinglab::server
