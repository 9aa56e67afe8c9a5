"""The SemGrasp method at a CPU's size: grasp tokens (:mod:`.tokenizer`)."""
