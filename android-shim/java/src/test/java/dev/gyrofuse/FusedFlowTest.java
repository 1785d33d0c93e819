package dev.gyrofuse;

import java.io.DataInputStream;
import java.io.FileInputStream;
import java.io.FileOutputStream;
import java.io.IOException;
import java.io.InputStream;
import java.io.OutputStream;
import java.nio.ByteBuffer;
import java.nio.ByteOrder;
import java.nio.FloatBuffer;
import java.nio.charset.StandardCharsets;
import java.nio.file.Files;
import java.nio.file.Paths;

/**
 * The GyroFlow+ network through {@link FlowModel} and {@link GyroFuse#fusedFlow}, on a gyrofuse
 * recording: {@code FusedFlowTest RECORDING MODEL IMAGE_A IMAGE_B FLOW_OUT}. Feeds an engine as
 * {@link ReplayTest} does, loads MODEL from a {@code byte[]} (as an app reads its asset) and
 * from a direct buffer, runs the fused flow of pair {@link ReplayTest#PAIR_FROM} → +1 on the
 * RGB8 images ("gyrofuse-plane 0 W H 3\n" + bytes: the decoded frames) and writes it to
 * FLOW_OUT as a little-endian Middlebury .flo followed by a line "homography" and the 9 doubles'
 * hex bits. Checks: the model's info, the same bits from {@link FlowModel#run} fed
 * {@link GyroFuse#field} at level 0 and from the model loaded from a direct buffer, every
 * documented exception (missing file, garbage bytes, null, read-only, foreign-order, too small
 * and overlapping buffers, a frame of the wrong size, an engine of another field mode, calls
 * after close) with outputs untouched. ffi/tests/model_e2e.rs compares FLOW_OUT with the C
 * client's and the command line's.
 */
final class FusedFlowTest {
    /** A value no output of the network takes: proof that a refused call wrote nothing. */
    static final float SENTINEL = -12345f;

    private FusedFlowTest() {}

    /** An RGB8 image file: width, height, then the bytes in a direct buffer. */
    static final class Image {
        int width;
        int height;
        ByteBuffer pixels;
    }

    static Image readImage(String path) throws IOException {
        try (InputStream in = new FileInputStream(path)) {
            DataInputStream data = new DataInputStream(in);
            StringBuilder header = new StringBuilder();
            for (int ch = data.read(); ch != '\n'; ch = data.read()) {
                if (ch < 0) {
                    throw new IOException(path + ": no header line");
                }
                header.append((char) ch);
            }
            String[] f = header.toString().split(" ");
            if (f.length != 5 || !f[0].equals("gyrofuse-plane") || !f[1].equals("0") || !f[4].equals("3")) {
                throw new IOException(path + ": not a level-0 RGB8 plane: " + header);
            }
            Image im = new Image();
            im.width = Integer.parseInt(f[2]);
            im.height = Integer.parseInt(f[3]);
            byte[] bytes = new byte[3 * im.width * im.height];
            data.readFully(bytes);
            im.pixels = ReplayTest.direct(bytes.length);
            im.pixels.put(bytes).clear();
            return im;
        }
    }

    static FloatBuffer floats(int n) {
        FloatBuffer b = ReplayTest.direct(4 * n).asFloatBuffer();
        for (int i = 0; i < n; i++) {
            b.put(i, SENTINEL);
        }
        return b;
    }

    static boolean untouched(FloatBuffer b) {
        for (int i = 0; i < b.capacity(); i++) {
            if (b.get(i) != SENTINEL) {
                return false;
            }
        }
        return true;
    }

    static boolean sameBits(FloatBuffer a, FloatBuffer b) {
        for (int i = 0; i < a.capacity(); i++) {
            if (Float.floatToRawIntBits(a.get(i)) != Float.floatToRawIntBits(b.get(i))) {
                return false;
            }
        }
        return a.capacity() == b.capacity();
    }

    public static void main(String[] args) throws IOException {
        if (args.length != 5) {
            System.err.println("usage: FusedFlowTest RECORDING MODEL IMAGE_A IMAGE_B FLOW_OUT");
            System.exit(2);
        }
        final ReplayTest.Recording r = ReplayTest.read(args[0]);
        final Image a = readImage(args[2]);
        final Image b = readImage(args[3]);
        final int w = a.width;
        final int h = a.height;
        ReplayTest.check(w == r.config.streamWidth && h == r.config.streamHeight, "images of the stream's size");
        byte[] onnx = Files.readAllBytes(Paths.get(args[1]));
        final int n = 2 * w * h;
        final FloatBuffer flow = floats(n);
        final FloatBuffer fusion = floats(w * h);
        final double[] hom = new double[9];

        ReplayTest.expect(ModelException.class, Result.MODEL_UNREADABLE, "missing file",
                () -> FlowModel.load("/nonexistent/model.onnx", 1));
        ReplayTest.expect(ModelException.class, Result.MODEL_INVALID, "garbage bytes",
                () -> FlowModel.load("not an ONNX model".getBytes(StandardCharsets.UTF_8), 1));
        ReplayTest.expect(InvalidArgumentException.class, Result.NULL_POINTER, "null path",
                () -> FlowModel.load((String) null, 1));
        ReplayTest.expect(InvalidArgumentException.class, Result.NULL_POINTER, "null bytes",
                () -> FlowModel.load((byte[]) null, 1));

        // Not a try resource: it is closed explicitly below, to check the calls after close.
        final FlowModel model = FlowModel.load(onnx, 1);
        try (GyroFuse g = new GyroFuse(r.config)) {
            ReplayTest.pushGyro(g, r);
            for (long[] f : r.frames) {
                g.pushFrame(f[0], f[1], f[2], f[3]);
            }
            ReplayTest.check(model.inputWidth() > 0 && model.inputHeight() > 0, "input size");
            ReplayTest.check(model.fieldMode() == r.config.fieldMode, "the model's field mode is the engine's");
            ReplayTest.check(model.threads() == 1, "threads");
            ReplayTest.check(model.precision() == FlowModel.PRECISION_F32 || model.precision() == FlowModel.PRECISION_INT8,
                    "precision");
            final long pa = ReplayTest.PAIR_FROM;
            final long pb = pa + 1;

            // Refused calls write nothing.
            final FloatBuffer shortFlow = floats(n - 1);
            ReplayTest.expect(InvalidArgumentException.class, Result.BUFFER_TOO_SMALL, "flow one float short",
                    () -> g.fusedFlow(model, pa, pb, a.pixels, b.pixels, w, h, 3 * w, shortFlow, null, null, null));
            ReplayTest.check(untouched(shortFlow), "a refused call leaves the flow");
            ReplayTest.expect(InvalidArgumentException.class, Result.NULL_POINTER, "null flow",
                    () -> g.fusedFlow(model, pa, pb, a.pixels, b.pixels, w, h, 3 * w, null, null, null, null));
            ReplayTest.expect(InvalidArgumentException.class, Result.NULL_POINTER, "null model",
                    () -> g.fusedFlow(null, pa, pb, a.pixels, b.pixels, w, h, 3 * w, flow, null, null, null));
            ReplayTest.expect(InvalidArgumentException.class, Result.BAD_BUFFER, "read-only flow",
                    () -> g.fusedFlow(model, pa, pb, a.pixels, b.pixels, w, h, 3 * w, flow.asReadOnlyBuffer(), null,
                            null, null));
            final FloatBuffer bigEndian = ByteBuffer.allocateDirect(4 * n).order(ByteOrder.BIG_ENDIAN).asFloatBuffer();
            if (ByteOrder.nativeOrder() != ByteOrder.BIG_ENDIAN) {
                ReplayTest.expect(InvalidArgumentException.class, Result.BAD_BUFFER, "foreign-order flow",
                        () -> g.fusedFlow(model, pa, pb, a.pixels, b.pixels, w, h, 3 * w, bigEndian, null, null, null));
            }
            ReplayTest.expect(InvalidArgumentException.class, Result.BAD_BUFFER, "heap flow",
                    () -> g.fusedFlow(model, pa, pb, a.pixels, b.pixels, w, h, 3 * w, FloatBuffer.allocate(n), null,
                            null, null));
            ReplayTest.expect(InvalidArgumentException.class, Result.BAD_BUFFER, "fusion map overlapping the flow",
                    () -> g.fusedFlow(model, pa, pb, a.pixels, b.pixels, w, h, 3 * w, flow, flow, null, null));
            ReplayTest.expect(InvalidArgumentException.class, Result.SIZE_MISMATCH, "half-size frames",
                    () -> g.fusedFlow(model, pa, pb, a.pixels, b.pixels, w / 2, h / 2, 3 * w, flow, null, null, null));
            ReplayTest.expect(InvalidArgumentException.class, Result.STRIDE_TOO_SMALL, "short stride",
                    () -> g.fusedFlow(model, pa, pb, a.pixels, b.pixels, w, h, 3 * w - 1, flow, null, null, null));
            ReplayTest.expect(FrameUnavailableException.class, Result.UNKNOWN_FRAME, "frames never pushed",
                    () -> g.fusedFlow(model, 5000, 5001, a.pixels, b.pixels, w, h, 3 * w, flow, null, null, null));
            ReplayTest.expect(InvalidArgumentException.class, Result.BUFFER_TOO_SMALL, "homography of 8",
                    () -> g.fusedFlow(model, pa, pb, a.pixels, b.pixels, w, h, 3 * w, flow, null, null, new double[8]));
            Config banded = ReplayTest.read(args[0]).config;
            banded.fieldMode = GyroFuse.FIELD_MODE_BANDED;
            try (GyroFuse other = new GyroFuse(banded)) {
                ReplayTest.expect(ModelException.class, Result.MODEL_FIELD_MODE, "an engine of another field mode",
                        () -> other.fusedFlow(model, pa, pb, a.pixels, b.pixels, w, h, 3 * w, flow, null, null, null));
            }
            ReplayTest.check(untouched(flow) && untouched(fusion), "refused calls leave the outputs");

            g.fusedFlow(model, pa, pb, a.pixels, b.pixels, w, h, 3 * w, flow, fusion, null, hom);
            boolean weights = true;
            for (int i = 0; i < w * h; i++) {
                weights &= fusion.get(i) >= 0f && fusion.get(i) <= 1f;
            }
            ReplayTest.check(weights, "the fusion map is a weight");
            ReplayTest.check(Math.abs(hom[8] - 1.0) < 1e-12, "h33 = 1");

            // FlowModel.run fed the engine's level-0 field, and a model loaded from a direct
            // buffer: the same bits.
            FloatBuffer gyro = ReplayTest.direct(4 * n).asFloatBuffer();
            g.field(pa, pb, 0, GyroFuse.DIRECTION_FORWARD, gyro, w, h, 2 * w);
            ByteBuffer mapped = ReplayTest.direct(onnx.length);
            mapped.put(onnx).flip();
            try (FlowModel again = FlowModel.load(mapped, 1)) {
                FloatBuffer flow2 = floats(n);
                double[] hom2 = new double[9];
                again.run(a.pixels, b.pixels, w, h, 3 * w, gyro, flow2, null, null, hom2);
                ReplayTest.check(sameBits(flow, flow2), "FlowModel.run on the engine's field = fusedFlow");
                ReplayTest.check(java.util.Arrays.equals(hom, hom2), "the same homography");
                ReplayTest.expect(InvalidArgumentException.class, Result.BAD_BUFFER, "flow overlapping the gyro field",
                        () -> again.run(a.pixels, b.pixels, w, h, 3 * w, gyro, gyro, null, null, null));
            }

            try (OutputStream out = new FileOutputStream(args[4])) {
                ByteBuffer flo = ByteBuffer.allocate(12 + 4 * n).order(ByteOrder.LITTLE_ENDIAN);
                flo.putFloat(202021.25f).putInt(w).putInt(h);
                for (int i = 0; i < n; i++) {
                    flo.putFloat(flow.get(i));
                }
                out.write(flo.array());
                StringBuilder line = new StringBuilder("homography");
                for (double v : hom) {
                    line.append(' ').append(String.format("%016x", Double.doubleToRawLongBits(v)));
                }
                out.write((line + "\n").getBytes(StandardCharsets.UTF_8));
            }
            model.close();
            ReplayTest.expect(IllegalStateException.class, null, "a run after close",
                    () -> model.run(a.pixels, b.pixels, w, h, 3 * w, flow, flow, null, null, null));
            ReplayTest.expect(IllegalStateException.class, null, "a fused flow after the model's close",
                    () -> g.fusedFlow(model, pa, pb, a.pixels, b.pixels, w, h, 3 * w, flow, null, null, null));
        }
        if (ReplayTest.failures() > 0) {
            System.err.println("FusedFlowTest: " + ReplayTest.failures() + " checks failed");
            System.exit(1);
        }
        System.out.println("FusedFlowTest: every check passed");
    }
}
