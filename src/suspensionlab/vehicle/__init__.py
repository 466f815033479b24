"""The whole vehicle: a full car (7 degrees of freedom) with four electrohydraulic corners."""
