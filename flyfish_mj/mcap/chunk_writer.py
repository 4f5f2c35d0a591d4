"""Messages into python mcap's open chunk in bulk: the bytes `Writer.add_message` writes, cheaper.

`Writer.add_message` builds a Message dataclass and writes it field by field through a
RecordBuilder (about 30 us a message here). `ChunkWriter.add` packs each Message record with one
struct call into the chunk builder's buffer and does the same bookkeeping add_message does (the
file's statistics, the chunk's time range and message index), closing the chunk where
add_message would (once the chunk is past its size), so the file is byte for byte the one
add_message writes (tests/outputs/test_mcap.py checks it). It reaches into the Writer's private
state, so `ChunkWriter.of` returns None for a Writer that does not have it (another mcap
version, or no chunking) and the caller then uses add_message.
"""

from __future__ import annotations

import struct
import threading
import zlib
from collections import OrderedDict

import zstandard
from mcap.records import Chunk, ChunkIndex, MessageIndex
from mcap.writer import CompressionType, IndexType

_HEAD = struct.Struct("<BQHIQQ")  # opcode, record length, channel id, sequence, log time, publish time
_OP_MESSAGE = 0x05
_OP_MESSAGE_INDEX = 0x07
# the compressed bytes and CRC of the last few chunks, by their uncompressed bytes: a log's first
# chunk (its schemas, channels and the /scene meshes, ~350 kB) is the same for every run of a
# design, and its zstd is ~1.2 ms of a 35 deg glide's log
_CACHE: "OrderedDict[bytes, tuple[bytes, int]]" = OrderedDict()
_CACHE_MAX = 8
_CACHE_MIN_BYTES = 128 * 1024  # smaller chunks are the run's samples: never the same twice
_CACHE_LOCK = threading.Lock()


def _compress(data: bytes) -> tuple[bytes, int]:
    """Returns (zstandard.compress(data), zlib.crc32(data)), from the cache where data was seen."""
    if len(data) < _CACHE_MIN_BYTES:
        return zstandard.compress(data), zlib.crc32(data)
    with _CACHE_LOCK:
        hit = _CACHE.get(data)
        if hit is not None:
            _CACHE.move_to_end(data)
            return hit
    out = (zstandard.compress(data), zlib.crc32(data))
    with _CACHE_LOCK:
        _CACHE[data] = out
        while len(_CACHE) > _CACHE_MAX:
            _CACHE.popitem(last=False)
    return out


class _Index(MessageIndex):
    """A chunk's MessageIndex whose record is packed with one struct call (MessageIndex.write
    writes it 8 bytes at a time): the same bytes."""

    def write(self, stream) -> None:
        n = len(self.records)
        flat = [v for rec in self.records for v in rec]
        stream.write(struct.pack(f"<BQHI{2 * n}Q", _OP_MESSAGE_INDEX, 6 + 16 * n, self.channel_id, 16 * n, *flat))


class ChunkWriter:
    """Writes Message records into a chunked mcap Writer's open chunk (see module docstring)."""

    def __init__(self, writer, stats, builder, chunk_size: int):
        self._w, self._stats, self._cb, self._size = writer, stats, builder, chunk_size
        self._stream, self._rb = writer._Writer__stream, writer._Writer__record_builder
        self._flush, self._indices = writer._Writer__flush, writer._Writer__chunk_indices
        self._index_messages = bool(writer._Writer__index_types & IndexType.MESSAGE)
        # the chunk closes here, where Writer.add_message would close it; a chunk closed by the
        # Writer itself (register_schema, finish) goes through Writer.__finalize_chunk
        writer._Writer__finalize_chunk = self._finalize

    @classmethod
    def of(cls, writer, chunk_size: int) -> "ChunkWriter | None":
        """Returns a ChunkWriter for `writer` (made with chunk_size), or None where its internals differ."""
        try:
            stats = writer._Writer__statistics
            builder = writer._Writer__chunk_builder
            ok = (builder is not None and writer._Writer__chunk_size == chunk_size
                  and callable(writer._Writer__finalize_chunk) and callable(writer._Writer__flush)
                  and writer._Writer__compression == CompressionType.ZSTD and writer._Writer__enable_crcs
                  and not writer._Writer__enable_data_crcs
                  and hasattr(writer._Writer__stream, "tell") and isinstance(writer._Writer__chunk_indices, list)
                  and hasattr(builder.record_writer, "_buffer") and hasattr(builder, "message_indices")
                  and hasattr(stats, "channel_message_counts"))
        except AttributeError:
            return None
        return cls(writer, stats, builder, chunk_size) if ok else None

    def add(self, rows) -> None:
        """Writes [(channel id, log time ns, data, sequence)] in order; publish time = log time."""
        st, cb, size, pack = self._stats, self._cb, self._size, _HEAD.pack
        counts = st.channel_message_counts
        for c, ns, data, seq in rows:
            if st.message_count == 0:
                st.message_start_time = ns
            elif ns < st.message_start_time:
                st.message_start_time = ns
            if ns > st.message_end_time:
                st.message_end_time = ns
            counts[c] += 1
            st.message_count += 1
            # ChunkBuilder.add_message
            if cb.num_messages == 0:
                cb.message_start_time = ns
            elif ns < cb.message_start_time:
                cb.message_start_time = ns
            if ns > cb.message_end_time:
                cb.message_end_time = ns
            buf = cb.record_writer._buffer
            idx = cb.message_indices.get(c)
            if not idx:
                idx = cb.message_indices[c] = _Index(channel_id=c, records=[])
            idx.records.append((ns, buf.tell()))
            cb.num_messages += 1
            buf.write(pack(_OP_MESSAGE, 22 + len(data), c, seq, ns, ns))
            buf.write(data)
            if buf.tell() > size:  # Writer.__maybe_finalize_chunk
                self._finalize()

    def _finalize(self) -> None:
        """Writer.__finalize_chunk (mcap 1.x, zstd, CRCs on, no data-section CRC) with the
        compression from _compress: the Chunk record, then its message indexes, the same bytes."""
        cb = self._cb
        if cb.num_messages == 0:
            return
        self._stats.chunk_count += 1
        data = cb.end()
        compressed, crc = _compress(data)
        chunk = Chunk(compression="zstd", data=compressed, message_start_time=cb.message_start_time,
                      message_end_time=cb.message_end_time, uncompressed_crc=crc, uncompressed_size=len(data))
        self._flush()
        start = self._stream.tell()
        rb = self._rb
        chunk.write(rb)
        index = ChunkIndex(message_start_time=chunk.message_start_time, message_end_time=chunk.message_end_time,
                           chunk_start_offset=start, chunk_length=rb.count, message_index_offsets={},
                           message_index_length=0, compression=chunk.compression, compressed_size=len(compressed),
                           uncompressed_size=chunk.uncompressed_size)
        self._flush()
        index_start = self._stream.tell()
        if self._index_messages:
            for cid, idx in cb.message_indices.items():
                index.message_index_offsets[cid] = index_start + rb.count
                idx.write(rb)
        index.message_index_length = rb.count
        self._flush()
        self._indices.append(index)
        cb.reset()
