// The studio's receive path at the link's full rate: three-finger telemetry
// at 1 kHz (plus the virtual gripper's plant_truth after each, and an event
// every 100 ms) through LinkReader → SessionModel, from memory and from a
// QBuffer, with and without CSV recording. Prints frames/s against the
// 2,000 frames/s the SIL sends, bytes/s against 921600 baud (92,160 bytes/s),
// and the model's memory after ten minutes of telemetry (bounded by its
// window). Run: build/host-release/bench/studio/studio_link_model_bench
#include <benchmark/benchmark.h>
#include <sys/resource.h>
#include <unistd.h>

#include <QtCore/QBuffer>
#include <QtCore/QByteArray>
#include <array>
#include <cmath>
#include <cstdio>
#include <string>

#include "ropegrip/studio/link/link_reader.hpp"
#include "ropegrip/studio/model/session_model.hpp"
#include "ropegrip/studio/record/csv_recording.hpp"

namespace {

namespace p = ropegrip::protocol;
using ropegrip::studio::link::LinkReader;
using ropegrip::studio::model::ModelOptions;
using ropegrip::studio::model::SessionModel;
using ropegrip::studio::record::CsvRecorder;

constexpr double kBaudBytesPerS = 921600.0 / 10.0;  // 8N1: 10 bits a byte
constexpr int kTicksPerSecond = 1000;

template <class Message>
void append(QByteArray& out, const Message& m, std::uint16_t seq) {
  std::array<std::uint8_t, p::kMaxFrameBytes> buf{};
  const p::EncodeResult r = p::encode_message(m, seq, buf.data(), buf.size());
  out.append(reinterpret_cast<const char*>(buf.data()), static_cast<qsizetype>(r.size));
}

// One second of the link: 1,000 telemetry frames, each followed by its
// plant_truth when `truth`, and 10 events. Times continue from *time_us.
struct Second {
  QByteArray bytes;
  int frames = 0;
  int telemetry_bytes = 0;  // the telemetry frames alone (what real hardware sends)
};

Second make_second(bool truth) {
  Second s;
  std::uint16_t seq = 0;
  for (int k = 0; k < kTicksPerSecond; ++k) {
    p::Telemetry t;
    t.time_us = 1000u * static_cast<std::uint32_t>(k);
    t.state = p::GripperState::kContact;
    t.microsteps = 20000 + 20 * k;
    for (int i = 0; i < 3; ++i) {
      p::FingerTelemetry& f = t.fingers[static_cast<std::size_t>(i)];
      f.adc_code = static_cast<std::uint16_t>(2000 + k % 97 + i);
      f.contact = 1;
      f.node = static_cast<std::int16_t>(12 + i);
      f.position_mm = 20.0f + 0.001f * static_cast<float>(k);
      f.force_n = 0.01f * static_cast<float>(k) + static_cast<float>(i);
      f.confidence = 0.9f;
    }
    const int before = static_cast<int>(s.bytes.size());
    append(s.bytes, t, seq++);
    s.telemetry_bytes += static_cast<int>(s.bytes.size()) - before;
    ++s.frames;
    if (truth) {
      p::PlantTruth pt;
      pt.time_us = t.time_us;
      for (int i = 0; i < 3; ++i) {
        pt.fingers[static_cast<std::size_t>(i)] = {
            t.fingers[static_cast<std::size_t>(i)].force_n * 1.01f,
            t.fingers[static_cast<std::size_t>(i)].force_n, 20.0f, 1};
      }
      append(s.bytes, pt, seq++);
      ++s.frames;
    }
    if (k % 100 == 50) {
      p::Event e;
      e.kind = p::EventKind::kContact;
      e.finger = 1;
      e.time_us = t.time_us;
      append(s.bytes, e, seq++);
      ++s.frames;
    }
  }
  return s;
}

struct Pipeline {
  explicit Pipeline(ModelOptions o = {}) : model(o) {
    QObject::connect(&reader, &LinkReader::telemetryReceived,
                     [this](const p::Telemetry& t, quint16 seq) {
                       model.add_telemetry(t, seq);
                       if (recorder) recorder->write_telemetry(0.0, seq, t);
                     });
    QObject::connect(&reader, &LinkReader::plantTruthReceived,
                     [this](const p::PlantTruth& t, quint16 seq) {
                       model.add_plant_truth(t);
                       if (recorder) recorder->write_truth(0.0, seq, t);
                     });
    QObject::connect(&reader, &LinkReader::eventReceived, [this](const p::Event& e, quint16 seq) {
      model.add_event(e);
      if (recorder) recorder->write_event(0.0, seq, e);
    });
  }
  LinkReader reader;
  SessionModel model;
  CsvRecorder* recorder = nullptr;
};

void report(benchmark::State& state, const Second& s, double wire_bytes_per_second) {
  const auto seconds = static_cast<double>(state.iterations());
  state.SetItemsProcessed(static_cast<std::int64_t>(seconds * s.frames));
  state.SetBytesProcessed(static_cast<std::int64_t>(seconds * static_cast<double>(s.bytes.size())));
  // How many times faster than the link can deliver: 1 s of link data per iteration.
  state.counters["link_seconds_per_s"] = benchmark::Counter(seconds, benchmark::Counter::kIsRate);
  state.counters["link_bytes_per_s"] = wire_bytes_per_second;
}

void BM_ReaderToModel(benchmark::State& state) {
  const bool truth = state.range(0) != 0;
  const Second s = make_second(truth);
  Pipeline pipe;
  for (auto _ : state) pipe.reader.feed(s.bytes.constData(), s.bytes.size());
  report(state, s, static_cast<double>(s.bytes.size()));
  state.counters["dropped"] = pipe.reader.counters().decoder.dropped_frames;
  state.SetLabel(truth ? "telemetry + plant_truth (virtual gripper)" : "telemetry (hardware)");
}
BENCHMARK(BM_ReaderToModel)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_QBufferReaderToModel(benchmark::State& state) {
  const Second s = make_second(true);
  Pipeline pipe;
  for (auto _ : state) {
    QByteArray copy = s.bytes;
    QBuffer buffer(&copy);
    buffer.open(QIODevice::ReadOnly);
    pipe.reader.attach(&buffer);  // reads it all
    pipe.reader.attach(nullptr);
  }
  report(state, s, static_cast<double>(s.bytes.size()));
}
BENCHMARK(BM_QBufferReaderToModel)->Unit(benchmark::kMillisecond);

void BM_ReaderToModelAndCsv(benchmark::State& state) {
  const Second s = make_second(true);
  Pipeline pipe;
  CsvRecorder rec;
  const std::string path = "/tmp/ropegrip_bench_" + std::to_string(::getpid()) + ".csv";
  rec.open(path, {});
  pipe.recorder = &rec;
  for (auto _ : state) pipe.reader.feed(s.bytes.constData(), s.bytes.size());
  rec.close();
  std::remove(path.c_str());
  report(state, s, static_cast<double>(s.bytes.size()));
}
BENCHMARK(BM_ReaderToModelAndCsv)->Unit(benchmark::kMillisecond);

long max_rss_kb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss;
}

// Ten minutes of 1 kHz telemetry + truth into a model with a 60 s window:
// its memory stays at the window's, the process's peak RSS stops growing.
void BM_TenMinutesBoundedMemory(benchmark::State& state) {
  const Second s = make_second(true);
  for (auto _ : state) {
    ModelOptions o;
    o.window_s = 60.0;
    Pipeline pipe(o);
    std::size_t after_window = 0;
    long rss_after_window = 0;
    for (int second = 0; second < 600; ++second) {
      // Each second's frames are the same bytes: the device clock restarts
      // every second, which the model counts and keeps time across.
      pipe.reader.feed(s.bytes.constData(), s.bytes.size());
      if (second == 120) {
        after_window = pipe.model.memory_bytes();
        rss_after_window = max_rss_kb();
      }
    }
    state.counters["model_MB_at_2min"] = static_cast<double>(after_window) / 1e6;
    state.counters["model_MB_at_10min"] = static_cast<double>(pipe.model.memory_bytes()) / 1e6;
    state.counters["rss_growth_MB_2_to_10min"] =
        static_cast<double>(max_rss_kb() - rss_after_window) / 1e3;
    state.counters["samples_kept"] = static_cast<double>(pipe.model.samples().size());
  }
}
BENCHMARK(BM_TenMinutesBoundedMemory)->Iterations(1)->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  const Second hw = make_second(false);
  std::printf(
      "link budget: 921600 baud = %.0f bytes/s; 3-finger telemetry at 1 kHz = %d bytes/s "
      "(%.0f %% of the link); with plant_truth (virtual gripper, a pty: no baud limit) = "
      "%lld bytes/s\n",
      kBaudBytesPerS, hw.telemetry_bytes, 100.0 * hw.telemetry_bytes / kBaudBytesPerS,
      static_cast<long long>(make_second(true).bytes.size()));
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
