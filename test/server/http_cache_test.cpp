// Conditional GET, gzip and the response cache: entity tags that name the
// content, 304 on a match, gzip that inflates to the same bytes, the result's
// series only on request, and versioned npm asset URLs kept for a year.
#include <gtest/gtest.h>
#include <zlib.h>

#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <regex>
#include <string>

#include "analysis/swing_analysis.hpp"
#include "pipeline/analyze.hpp"
#include "pipeline/result_document.hpp"
#include "server/http_cache.hpp"
#include "server/router.hpp"
#include "server/services.hpp"
#include "simulation/presets.hpp"
#include "simulation/simulator.hpp"
#include "storage/store.hpp"

namespace swinglab::server {
namespace {

using Headers = std::vector<std::pair<std::string, std::string>>;

std::string gunzip(const std::string& compressed) {
  z_stream stream{};
  EXPECT_EQ(inflateInit2(&stream, 15 + 16), Z_OK);
  std::string out;
  std::string chunk(64 * 1024, '\0');
  stream.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(compressed.data()));
  stream.avail_in = static_cast<uInt>(compressed.size());
  int status = Z_OK;
  while (status == Z_OK) {
    stream.next_out = reinterpret_cast<Bytef*>(chunk.data());
    stream.avail_out = static_cast<uInt>(chunk.size());
    status = inflate(&stream, Z_NO_FLUSH);
    out.append(chunk.data(), chunk.size() - stream.avail_out);
  }
  EXPECT_EQ(status, Z_STREAM_END);
  inflateEnd(&stream);
  return out;
}

TEST(EntityTags, IfNoneMatchUsesTheWeakComparisonOverAList) {
  EXPECT_TRUE(if_none_match_hits("\"a1\"", "\"a1\""));
  EXPECT_TRUE(if_none_match_hits("\"x\", W/\"a1\"", "\"a1\""));
  EXPECT_TRUE(if_none_match_hits("*", "\"a1\""));
  EXPECT_FALSE(if_none_match_hits("\"a1-gzip\"", "\"a1\""));
  EXPECT_FALSE(if_none_match_hits("\"a\"", "\"a1\""));
  EXPECT_FALSE(if_none_match_hits("", "\"a1\""));
}

TEST(ContentCoding, GzipIsChosenOnlyWhenAcceptedWithAPositiveWeight) {
  EXPECT_FALSE(accepts_gzip(std::nullopt));
  EXPECT_TRUE(accepts_gzip("gzip, deflate, br"));
  EXPECT_TRUE(accepts_gzip("deflate, GZIP;q=0.8"));
  EXPECT_FALSE(accepts_gzip("gzip;q=0"));
  EXPECT_FALSE(accepts_gzip("gzip;q=0.0, *;q=1"));  // the named coding wins over "*"
  EXPECT_TRUE(accepts_gzip("*;q=0.5"));
  EXPECT_FALSE(accepts_gzip("identity"));
  EXPECT_FALSE(accepts_gzip("gzip;q=high"));  // a garbled weight never enables a coding
  EXPECT_TRUE(accepts_gzip("gzip;q=0.001"));
  EXPECT_TRUE(accepts_gzip("gzip; q=1.000"));
  EXPECT_FALSE(accepts_gzip("gzip;q=1.5"));    // above 1: not a qvalue
  EXPECT_FALSE(accepts_gzip("gzip;q=0.0001"));  // four decimals: not a qvalue
  EXPECT_FALSE(accepts_gzip("gzip;q=.5"));
}

TEST(ContentCoding, GzipInflatesToTheSameBytes) {
  std::string text;
  for (int i = 0; i < 5000; ++i) text += "{\"heading_deg\":" + std::to_string(i * 0.072) + "},";
  const std::optional<std::string> compressed = gzip_compress(text);
  ASSERT_TRUE(compressed);
  EXPECT_LT(compressed->size(), text.size() / 3);
  EXPECT_EQ(gunzip(*compressed), text);
}

TEST(ResponseCacheBudget, EvictsTheLeastRecentlyUsedBeyondItsBytes) {
  ResponseCache cache(100);
  cache.insert("a", std::string(40, 'a'));
  cache.insert("b", std::string(40, 'b'));
  ASSERT_TRUE(cache.find("a"));  // a is now the most recent
  cache.insert("c", std::string(40, 'c'));
  EXPECT_TRUE(cache.find("a"));
  EXPECT_FALSE(cache.find("b"));
  EXPECT_TRUE(cache.find("c"));
  EXPECT_EQ(cache.bytes(), 80U);
  EXPECT_EQ(cache.insert("huge", std::string(101, 'h'))->size(), 101U);  // served, not kept
  EXPECT_FALSE(cache.find("huge"));
  EXPECT_EQ(cache.bytes(), 80U);
}

class AnalysisCaching : public ::testing::Test {
 protected:
  void SetUp() override {
    storage::Result<storage::Store> opened = storage::Store::open(":memory:");
    ASSERT_TRUE(opened.has_value()) << opened.error().message;
    store_.emplace(std::move(*opened));
    auto spec = simulation::preset("soft2");
    ASSERT_TRUE(spec.has_value());
    auto log = simulation::simulate(*spec, 5);
    ASSERT_TRUE(log.has_value());
    storage::NewLog new_log;
    new_log.samples = log->table;
    new_log.bytes = "simulated soft2";
    storage::Result<storage::InsertOutcome> outcome = store_->insert_log(new_log);
    ASSERT_TRUE(outcome.has_value()) << outcome.error().message;
    id_ = outcome->log.id;
    save_result();
  }

  void save_result() {
    std::expected<pipeline::ComputedResult, pipeline::PipelineError> computed =
        pipeline::compute_result(*store_, id_, {});
    ASSERT_TRUE(computed.has_value()) << computed.error().message;
    ASSERT_TRUE(store_->save_analysis(id_, std::string(analysis::kAnalysisVersion),
                                      computed->analysis.parameters_key, computed->analysis.result));
  }

  Response get(const std::string& query, Headers headers = {}) {
    Services services{*store_, config_, metrics_, {}, &cache_};
    return dispatch(make_request("GET", "/api/v1/logs/" + std::to_string(id_) + "/analysis" + query,
                                 std::move(headers), {}),
                    services);
  }

  // The I/O thread's try: nullopt when the request must go to the handler pool.
  std::optional<Response> get_quickly(const std::string& query, Headers headers = {}) {
    Services services{*store_, config_, metrics_, {}, &cache_, true};
    Request request = make_request("GET", "/api/v1/logs/" + std::to_string(id_) + "/analysis" + query,
                                   std::move(headers), {});
    return answer_quickly(request, services);
  }

  std::optional<storage::Store> store_;
  ServerConfig config_;
  Metrics metrics_;
  ResponseCache cache_{1U << 24U};
  std::int64_t id_ = 0;
};

TEST_F(AnalysisCaching, TheQuickPathServesOnlyCachedBytesOfTheLatestResult) {
  EXPECT_FALSE(get_quickly("?include=series")) << "nothing cached yet: the handler pool builds the document";
  const Response full = get("?include=series");
  ASSERT_EQ(full.status, 200);
  std::optional<Response> quick = get_quickly("?include=series");
  ASSERT_TRUE(quick);
  EXPECT_EQ(quick->status, 200);
  EXPECT_EQ(quick->content(), full.content());
  EXPECT_EQ(quick->header("etag"), full.header("etag"));
  EXPECT_FALSE(get_quickly("")) << "the figures alone are another document, not cached yet";
  std::optional<Response> revalidated = get_quickly("?include=series", {{"if-none-match", std::string(*full.header("etag"))}});
  ASSERT_TRUE(revalidated);
  EXPECT_EQ(revalidated->status, 304);
  std::optional<Response> packed = get_quickly("?include=series", {{"accept-encoding", "gzip"}});
  ASSERT_TRUE(packed);
  EXPECT_EQ(packed->header("content-encoding"), "gzip");
  EXPECT_EQ(gunzip(std::string(packed->content())), full.content());
  std::optional<Response> refused = get_quickly("?include=everything");
  ASSERT_TRUE(refused) << "a bad query is refused by the checks every route gets";
  EXPECT_EQ(refused->status, 400);

  // A new result has a new stamp: its bytes are not cached, so the pool answers.
  ASSERT_TRUE(store_->save_analysis(id_, std::string(analysis::kAnalysisVersion), "other parameters",
                                    "{\"status\":\"ok\",\"log_id\":1}"));
  EXPECT_FALSE(get_quickly("?include=series"));
  const Response changed = get("?include=series");
  EXPECT_NE(changed.header("etag"), full.header("etag"));
  ASSERT_TRUE(get_quickly("?include=series"));
  EXPECT_EQ(get_quickly("?include=series")->header("etag"), changed.header("etag"));
}

TEST_F(AnalysisCaching, TheSeriesIsSentOnlyWhenAskedFor) {
  const Response figures = get("");
  ASSERT_EQ(figures.status, 200) << figures.content();
  const nlohmann::json document = nlohmann::json::parse(figures.content());
  EXPECT_FALSE(document.contains("series"));
  EXPECT_TRUE(document.contains("ellipse"));
  EXPECT_EQ(document.at("stale"), false);
  const Response full = get("?include=series");
  ASSERT_EQ(full.status, 200);
  EXPECT_EQ(nlohmann::json::parse(full.content()).at("series").at("raw").at("x").size(), pipeline::kStoredSeriesPoints);
  // The series (rounded to the data's precision) is still nine tenths of the document.
  EXPECT_GT(full.content().size(), 8 * figures.content().size());
  EXPECT_NE(full.header("etag"), figures.header("etag"));
  EXPECT_EQ(get("?include=everything").status, 400);
}

TEST_F(AnalysisCaching, ARepeatedGetWithItsTagIsANotModifiedWithoutBody) {
  const Response first = get("?include=series");
  ASSERT_EQ(first.status, 200);
  ASSERT_TRUE(first.header("etag"));
  EXPECT_EQ(first.header("cache-control"), "no-cache");
  const std::string etag(*first.header("etag"));
  const Response again = get("?include=series", {{"if-none-match", etag}});
  EXPECT_EQ(again.status, 304);
  EXPECT_TRUE(again.content().empty());
  EXPECT_EQ(again.header("etag"), etag);
  EXPECT_EQ(get("?include=series").content(), first.content());  // the cached bytes are the same document

  // A new result (a reprocess) has another tag: the old one no longer matches.
  ASSERT_TRUE(store_->save_analysis(id_, std::string(analysis::kAnalysisVersion), "other parameters",
                                    "{\"status\":\"ok\",\"log_id\":1}"));
  const Response changed = get("?include=series", {{"if-none-match", etag}});
  EXPECT_EQ(changed.status, 200);
  EXPECT_NE(changed.header("etag"), etag);
}

TEST_F(AnalysisCaching, GzipIsAnotherRepresentationWithItsOwnTag) {
  const Response plain = get("?include=series");
  const Response packed = get("?include=series", {{"accept-encoding", "gzip, br"}});
  ASSERT_EQ(packed.status, 200);
  EXPECT_EQ(packed.header("content-encoding"), "gzip");
  EXPECT_EQ(packed.header("vary"), "Accept-Encoding");
  EXPECT_EQ(gunzip(std::string(packed.content())), plain.content());
  EXPECT_LT(packed.content().size(), plain.content().size() / 2);
  const std::string plain_tag(*plain.header("etag"));
  const std::string packed_tag(*packed.header("etag"));
  EXPECT_EQ(packed_tag, plain_tag.substr(0, plain_tag.size() - 1) + "-gzip\"");
  EXPECT_EQ(get("?include=series", {{"accept-encoding", "gzip"}, {"if-none-match", packed_tag}}).status, 304);
  // The identity tag names other bytes: a gzip client holding it gets the body.
  EXPECT_EQ(get("?include=series", {{"accept-encoding", "gzip"}, {"if-none-match", plain_tag}}).status, 200);
  EXPECT_EQ(get("?include=series", {{"accept-encoding", "gzip"}}).content(), packed.content());  // compressed once, kept
}

class VersionedAssets : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = std::filesystem::temp_directory_path() /
            ("swinglab-static-" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "-" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(root_ / "node_modules" / "chart-lib" / "dist");
    std::filesystem::create_directories(root_ / "node_modules" / "@scope" / "widget");
    write("index.html", "<!doctype html><title>swinglab</title>");
    write("node_modules/chart-lib/package.json", R"({"name":"chart-lib","version":"3.7.0"})");
    write("node_modules/chart-lib/dist/chart.min.js", std::string(4000, 'x'));
    write("node_modules/@scope/widget/package.json", R"({"name":"@scope/widget","version":"1.0.2"})");
    write("node_modules/@scope/widget/w.js", "export const w = 1;\n");
    config_.web_root = root_.string();
  }
  void TearDown() override { std::filesystem::remove_all(root_); }

  void write(const std::string& name, const std::string& text) { std::ofstream(root_ / name) << text; }

  Response get(const std::string& path, Headers headers = {}) {
    Services services{*store_, config_, metrics_, {}};
    return dispatch(make_request("GET", path, std::move(headers), {}), services);
  }

  std::filesystem::path root_;
  storage::Result<storage::Store> store_ = storage::Store::open(":memory:");
  ServerConfig config_;
  Metrics metrics_;
};

TEST_F(VersionedAssets, AVersionedUrlIsTheInstalledFileKeptForAYear) {
  const Response asset = get("/vendor/chart-lib@3.7.0/dist/chart.min.js");
  ASSERT_EQ(asset.status, 200) << asset.body;
  EXPECT_EQ(asset.body, std::string(4000, 'x'));
  EXPECT_EQ(asset.content_type, "text/javascript; charset=utf-8");
  EXPECT_EQ(asset.header("cache-control"), "public, max-age=31536000, immutable");
  EXPECT_EQ(get("/vendor/@scope/widget@1.0.2/w.js").status, 200);

  const Response other = get("/vendor/chart-lib@3.6.0/dist/chart.min.js");
  EXPECT_EQ(other.status, 404);
  EXPECT_NE(other.body.find("installed version is 3.7.0"), std::string::npos) << other.body;
  EXPECT_EQ(get("/vendor/chart-lib@3.7.0/dist/missing.js").status, 404);  // never the page instead
  EXPECT_EQ(get("/vendor/absent@1.0.0/a.js").status, 404);
  EXPECT_EQ(get("/vendor/chart-lib@3.7.0/../../index.html").status, 400);
}

TEST_F(VersionedAssets, EveryFileIsRevalidatedByItsTag) {
  const Response page = get("/logs/4");
  ASSERT_EQ(page.status, 200);
  EXPECT_EQ(page.header("cache-control"), "no-cache");
  ASSERT_TRUE(page.header("etag"));
  const Response again = get("/", {{"if-none-match", std::string(*page.header("etag"))}});
  EXPECT_EQ(again.status, 304);
  EXPECT_TRUE(again.body.empty());
  write("index.html", "<!doctype html><title>swinglab 2</title>");
  EXPECT_EQ(get("/", {{"if-none-match", std::string(*page.header("etag"))}}).status, 200);
}

// The page names Plotly by the version web/package.json pins: a version bump
// that forgets index.html would serve a 404 for the charts.
TEST(VersionedAssetsInTheTree, IndexHtmlNamesTheVersionsPackageJsonPins) {
  const std::filesystem::path web = std::filesystem::path(SWINGLAB_SOURCE_DIR) / "web";
  std::ifstream manifest_in(web / "package.json");
  const nlohmann::json manifest = nlohmann::json::parse(manifest_in);
  std::ifstream page_in(web / "index.html");
  const std::string page((std::istreambuf_iterator<char>(page_in)), std::istreambuf_iterator<char>());
  const std::regex vendor_url(R"(/vendor/([^"@/]+)@([^/"]+)/)");
  int named = 0;
  for (auto match = std::sregex_iterator(page.begin(), page.end(), vendor_url); match != std::sregex_iterator();
       ++match) {
    const std::string package = (*match)[1];
    ASSERT_TRUE(manifest.at("dependencies").contains(package)) << package;
    EXPECT_EQ(manifest.at("dependencies").at(package), (*match)[2].str()) << package;
    ++named;
  }
  EXPECT_EQ(named, static_cast<int>(manifest.at("dependencies").size()));
}

}  // namespace
}  // namespace swinglab::server
