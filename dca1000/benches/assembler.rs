//! Criterion benchmark of the frame assembler alone: packets → frames, no sockets.
//!
//! `cargo bench -p dca1000 --bench assembler`
#![expect(missing_docs, reason = "criterion_group! generates an undocumented public function")]

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use dca1000::{AssemblerConfig, FrameAssembler, StreamOrigin};

/// The RadarTrack frame: 182 loops × 3 TX × 4 RX × 256 samples × 4 bytes.
const FRAME_RADARTRACK_BYTES: usize = 2_236_416;
const PACKET_BYTES: usize = 1456;
const FRAMES: usize = 4;

fn assemble(c: &mut Criterion) {
    let payload = vec![0x5Au8; PACKET_BYTES];
    let packets = FRAME_RADARTRACK_BYTES * FRAMES / PACKET_BYTES;
    let mut group = c.benchmark_group("assembler");
    group.throughput(Throughput::Bytes((FRAME_RADARTRACK_BYTES * FRAMES) as u64));
    group.bench_function("in_order_4_radartrack_frames", |b| {
        let config =
            AssemblerConfig::new(FRAME_RADARTRACK_BYTES).with_origin(StreamOrigin::ByteCount(0));
        let mut asm = FrameAssembler::new(config);
        let mut byte_count = 0u64;
        b.iter(|| {
            for seq in 0..packets {
                asm.push(seq as u32, byte_count, &payload);
                byte_count += PACKET_BYTES as u64;
                while let Some(frame) = asm.pop_frame() {
                    asm.recycle(frame.bytes);
                }
            }
        });
    });
    group.bench_function("one_percent_loss_4_radartrack_frames", |b| {
        let config =
            AssemblerConfig::new(FRAME_RADARTRACK_BYTES).with_origin(StreamOrigin::ByteCount(0));
        let mut asm = FrameAssembler::new(config);
        let mut byte_count = 0u64;
        b.iter(|| {
            for seq in 0..packets {
                if seq % 100 != 37 {
                    asm.push(seq as u32, byte_count, &payload);
                }
                byte_count += PACKET_BYTES as u64;
                while let Some(frame) = asm.pop_frame() {
                    asm.recycle(frame.bytes);
                }
            }
        });
    });
    group.finish();
}

criterion_group!(benches, assemble);
criterion_main!(benches);
