# A Motion2Vec embedding of one stereo frame (Tanwani et al., ICRA 2020, Sec. III-A).
# Published by the embedder node on /motion2vec/embedding.

# Stamp of the source frame (the stereo pair's shared stamp); frame_id of the left camera.
std_msgs/Header header

# Index of the source frame in the embedder's input stream (0-based, after resampling).
uint64 frame_index

# Checkpoint that produced the vector: the hex SHA-256 prefix of its weights file.
string model_id

# The embedding, L2-normalised (unit norm); 32 values for the paper's model.
float32[] vector
