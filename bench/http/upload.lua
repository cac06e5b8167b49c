-- wrk script: POST a 3,600-sample CSV log, made unique per request by a comment
-- line so every upload is stored (and analysed) rather than answered as a duplicate.
local body_file = os.getenv("SWINGLAB_BENCH_LOG")
local file = assert(io.open(body_file, "rb"))
local log = file:read("*a")
file:close()
local counter = 0

request = function()
  counter = counter + 1
  local body = "# upload " .. tostring(counter) .. " " .. tostring(math.random(1, 1e9)) .. "\n" .. log
  return wrk.format("POST", "/api/v1/logs?case_label=original", {["Content-Type"] = "text/csv"}, body)
end
